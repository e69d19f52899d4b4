# cdhd_remote: slave-robot mapper, simulated slave robot, virtual-environment renderer,
# and the minimal echo force source.
# The virtual environment reads meshes through assimp (Debian libassimp-dev) and places the
# fingertips with the device model (cdhd_device, no DDS).
find_package(assimp REQUIRED)
cdhd_add_module(cdhd_remote DEPS cdhd_dds cdhd_device assimp::assimp)

# cdhd-echo: test force source / round-trip peer.
add_executable(cdhd-echo apps/cdhd_echo.cpp)
target_link_libraries(cdhd-echo PRIVATE cdhd_remote CLI11::CLI11)

# cdhd-mapper: the slave-robot mapper; cdhd-robot-sim: the simulated surgical robot.
add_executable(cdhd-mapper apps/cdhd_mapper.cpp)
target_link_libraries(cdhd-mapper PRIVATE cdhd_remote CLI11::CLI11 nlohmann_json::nlohmann_json)
add_executable(cdhd-robot-sim apps/cdhd_robot_sim.cpp)
target_link_libraries(cdhd-robot-sim PRIVATE cdhd_remote CLI11::CLI11 nlohmann_json::nlohmann_json)

# cdhd-virtual-env: the virtual-environment renderer (docs/virtual_env.md).
add_executable(cdhd-virtual-env apps/cdhd_virtual_env.cpp)
target_link_libraries(cdhd-virtual-env PRIVATE cdhd_remote CLI11::CLI11 nlohmann_json::nlohmann_json)

install(TARGETS cdhd-echo cdhd-mapper cdhd-robot-sim cdhd-virtual-env
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY ${CDHD_SOURCE_DIR}/deploy/scenes DESTINATION ${CMAKE_INSTALL_DATADIR}/cdhd)
# The mapper's and the robot's shipped configs, beside the other deploy files (<prefix>/share/cdhd/remote).
install(FILES ${PROJECT_SOURCE_DIR}/deploy/remote/mapper.yaml
              ${PROJECT_SOURCE_DIR}/deploy/remote/robot_sim.yaml
        DESTINATION ${CMAKE_INSTALL_DATADIR}/cdhd/remote)
