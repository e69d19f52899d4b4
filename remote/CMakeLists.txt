# cdhd_remote: slave-robot mapper, simulated slave robot, virtual-environment renderer,
# and the minimal echo force source.
cdhd_add_module(cdhd_remote DEPS cdhd_dds)

# cdhd-echo: test force source / round-trip peer.
add_executable(cdhd-echo apps/cdhd_echo.cpp)
target_link_libraries(cdhd-echo PRIVATE cdhd_remote CLI11::CLI11)

install(TARGETS cdhd-echo RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# cdhd-mapper: the slave-robot mapper; cdhd-robot-sim: the simulated surgical robot.
add_executable(cdhd-mapper apps/cdhd_mapper.cpp)
target_link_libraries(cdhd-mapper PRIVATE cdhd_remote CLI11::CLI11 nlohmann_json::nlohmann_json)
add_executable(cdhd-robot-sim apps/cdhd_robot_sim.cpp)
target_link_libraries(cdhd-robot-sim PRIVATE cdhd_remote CLI11::CLI11 nlohmann_json::nlohmann_json)
install(TARGETS cdhd-mapper cdhd-robot-sim RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# Their shipped configs, beside the other deploy files (<prefix>/share/cdhd/remote).
install(FILES ${PROJECT_SOURCE_DIR}/deploy/remote/mapper.yaml
              ${PROJECT_SOURCE_DIR}/deploy/remote/robot_sim.yaml
        DESTINATION ${CMAKE_INSTALL_DATADIR}/cdhd/remote)
