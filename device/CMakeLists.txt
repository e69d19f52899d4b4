# cdhd_device: the cable device itself (no DDS): geometry, kinematics, statics,
# tension distribution, workspace, design optimiser, simulated device.
cdhd_add_module(cdhd_device DEPS cdhd_base Eigen3::Eigen yaml-cpp)

# The `cdhd` command-line tool: one source file per subcommand under apps/.
file(GLOB CDHD_TOOL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/apps/*.cpp)
list(REMOVE_ITEM CDHD_TOOL_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/apps/cdhd_drive_sim.cpp)
add_executable(cdhd ${CDHD_TOOL_SOURCES})
target_link_libraries(cdhd PRIVATE cdhd_device CLI11::CLI11 nlohmann_json::nlohmann_json)

# GCC 12 at -O2 reports a false maybe-uninitialized inside Eigen's fixed-size Householder
# products (TriangularMatrixVector.h); -O3 (Release) does not. Silence it for this file only.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set_source_files_properties(src/model.cpp PROPERTIES COMPILE_OPTIONS -Wno-maybe-uninitialized)
endif()

# `cdhd-drive-sim`: eight simulated CiA 402 drives on the CAN-over-UDP bus (docs/can.md).
add_executable(cdhd-drive-sim apps/cdhd_drive_sim.cpp)
target_link_libraries(cdhd-drive-sim PRIVATE cdhd_device CLI11::CLI11 nlohmann_json::nlohmann_json)

install(TARGETS cdhd cdhd-drive-sim RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
