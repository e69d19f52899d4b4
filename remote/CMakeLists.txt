# cdhd_remote: slave-robot mapper, simulated surgical robot, virtual-environment renderer,
# and the echo test spring force source.
# The virtual environment reads meshes through assimp (Debian libassimp-dev) and places the
# fingertips with the device model (cdhd_device, no DDS).
find_package(assimp REQUIRED)
cdhd_add_module(cdhd_remote DEPS cdhd_dds cdhd_device assimp::assimp)

# cdhd-echo: the test spring force source / round-trip peer; cdhd-mapper: the slave-robot
# mapper; cdhd-robot-sim: the simulated surgical robot (docs/remote.md); cdhd-virtual-env:
# the virtual-environment renderer (docs/virtual_env.md).
add_executable(cdhd-echo apps/cdhd_echo.cpp)
target_link_libraries(cdhd-echo PRIVATE cdhd_remote CLI11::CLI11 nlohmann_json::nlohmann_json)
foreach(node mapper robot_sim virtual_env)
  string(REPLACE "_" "-" exe "cdhd-${node}")
  add_executable(${exe} apps/cdhd_${node}.cpp)
  target_link_libraries(${exe} PRIVATE cdhd_remote CLI11::CLI11 nlohmann_json::nlohmann_json)
endforeach()
# cdhd-bench: latency and dropout of each path (echo, virtual env, mapper -> robot) against
# Cyclone DDS ddsperf ping-pong; it starts the nodes above from its own directory.
add_executable(cdhd-bench apps/cdhd_bench.cpp)
target_link_libraries(cdhd-bench PRIVATE cdhd_remote CLI11::CLI11 nlohmann_json::nlohmann_json)
add_dependencies(cdhd-bench cdhd-echo cdhd-mapper cdhd-robot-sim cdhd-virtual-env)
# cdhd-wire-fault: a hostile or duplicated servo_cf writer for tests and fault plans
# (docs/dds.md, "A hostile or duplicated writer").
add_executable(cdhd-wire-fault apps/cdhd_wire_fault.cpp)
target_link_libraries(cdhd-wire-fault PRIVATE cdhd_dds CLI11::CLI11)
install(TARGETS cdhd-echo cdhd-mapper cdhd-robot-sim cdhd-virtual-env cdhd-bench cdhd-wire-fault
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY ${CDHD_SOURCE_DIR}/deploy/scenes DESTINATION ${CMAKE_INSTALL_DATADIR}/cdhd)
# The mapper's and the robot's shipped configs, beside the other deploy files
# (<prefix>/share/cdhd/remote).
install(FILES ${PROJECT_SOURCE_DIR}/deploy/remote/mapper.yaml
              ${PROJECT_SOURCE_DIR}/deploy/remote/robot_sim.yaml
        DESTINATION ${CMAKE_INSTALL_DATADIR}/cdhd/remote)

# cdhd_monitor (src/monitor*.cpp): the live view's library, kept out of cdhd_remote so the
# force-source nodes do not link the web server. cdhd-monitor serves the page in
# deploy/monitor with the scripts of libjs-three and libjs-chart.js.
find_package(PkgConfig REQUIRED)
pkg_check_modules(CPPHTTPLIB REQUIRED IMPORTED_TARGET GLOBAL cpp-httplib)
get_target_property(cdhd_remote_sources cdhd_remote SOURCES)
set(cdhd_monitor_sources ${cdhd_remote_sources})
list(FILTER cdhd_remote_sources EXCLUDE REGEX "/src/monitor[^/]*\\.cpp$")
list(FILTER cdhd_monitor_sources INCLUDE REGEX "/src/monitor[^/]*\\.cpp$")
set_property(TARGET cdhd_remote PROPERTY SOURCES ${cdhd_remote_sources})
add_library(cdhd_monitor ${cdhd_monitor_sources})
target_include_directories(cdhd_monitor PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(cdhd_monitor PUBLIC cdhd_dds cdhd_device nlohmann_json::nlohmann_json
                      PkgConfig::CPPHTTPLIB)
add_executable(cdhd-monitor apps/cdhd_monitor.cpp)
target_link_libraries(cdhd-monitor PRIVATE cdhd_monitor CLI11::CLI11)
install(TARGETS cdhd-monitor RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY ${CDHD_SOURCE_DIR}/deploy/monitor DESTINATION ${CMAKE_INSTALL_DATADIR}/cdhd)
