# The cable device (no DDS), in rooms by reason to change (docs/architecture.md):
#   model/   cdhd_model        geometry, IPK, statics, tension distribution, DPK and the pose
#                              estimator, workspace, design optimiser; the Device contract
#                              (device_interface.hpp) and its guard rules (backend_rules.hpp)
#   sim/     cdhd_sim_device   the quasi-static simulated device, backend `sim`
#   drives/  cdhd_drives       CAN bus (SocketCAN, UDP tunnel, in-process), CANopen CiA 301/402,
#                              the `can` backend, the CiA 402 drive simulator
#   (here)   cdhd_device       the backend registry (the one place that knows every backend) and
#                              the aggregate the master, the remote nodes and the tests link
add_subdirectory(model)
add_subdirectory(sim)
add_subdirectory(drives)
cdhd_add_module(cdhd_device DEPS cdhd_model cdhd_sim_device cdhd_drives)
cdhd_install_library(cdhd_model model ${CMAKE_CURRENT_SOURCE_DIR}/model/include)
cdhd_install_library(cdhd_sim_device sim_device ${CMAKE_CURRENT_SOURCE_DIR}/sim/include)
cdhd_install_library(cdhd_drives drives ${CMAKE_CURRENT_SOURCE_DIR}/drives/include)

# The `cdhd` command-line tool (the model and the workspace): one source file per subcommand
# under apps/; it links the model only.
file(GLOB CDHD_TOOL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/apps/*.cpp)
list(REMOVE_ITEM CDHD_TOOL_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/apps/cdhd_drive_sim.cpp)
add_executable(cdhd ${CDHD_TOOL_SOURCES})
target_link_libraries(cdhd PRIVATE cdhd_model CLI11::CLI11 nlohmann_json::nlohmann_json)

# `cdhd-drive-sim`: eight simulated CiA 402 drives on the CAN-over-UDP bus (docs/can.md).
add_executable(cdhd-drive-sim apps/cdhd_drive_sim.cpp)
target_link_libraries(cdhd-drive-sim PRIVATE cdhd_drives CLI11::CLI11 nlohmann_json::nlohmann_json)

install(TARGETS cdhd cdhd-drive-sim RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
