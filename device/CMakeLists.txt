# cdhd_device: the cable device itself (no DDS): geometry, kinematics, statics,
# tension distribution, workspace, design optimiser, simulated device.
cdhd_add_module(cdhd_device DEPS cdhd_common Eigen3::Eigen yaml-cpp)

# The `cdhd` command-line tool: one source file per subcommand under apps/.
file(GLOB CDHD_TOOL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/apps/*.cpp)
add_executable(cdhd ${CDHD_TOOL_SOURCES})
target_link_libraries(cdhd PRIVATE cdhd_device CLI11::CLI11)
