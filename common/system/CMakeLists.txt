# cdhd_system: the whole-system launcher as a library (docs/system.md): the system and plan
# YAML (spec), the node processes (supervision), the fault plan (faults), the status topics
# (monitor), the per-second line (status_line) and the report (report); launcher.cpp ties
# them together. Depends on the base and the DDS layer only: it starts the nodes as
# processes and links none of them. Static, also with BUILD_SHARED_LIBS: it is cdhd-launch's,
# not part of the SDK.
file(GLOB cdhd_system_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(cdhd_system STATIC ${cdhd_system_sources})
target_include_directories(cdhd_system PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(cdhd_system PUBLIC cdhd_dds nlohmann_json::nlohmann_json yaml-cpp)

# cdhd-launch: the whole system from deploy/system/system.yaml. Built into build/master, the
# path every script and document uses (as cdhd-topic is built beside the `cdhd` tool).
add_executable(cdhd-launch apps/cdhd_launch.cpp)
target_link_libraries(cdhd-launch PRIVATE cdhd_system CLI11::CLI11)
set_target_properties(cdhd-launch PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/master)
install(TARGETS cdhd-launch RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY ${CDHD_SOURCE_DIR}/deploy/system DESTINATION ${CMAKE_INSTALL_DATADIR}/cdhd)
install(FILES ${CDHD_SOURCE_DIR}/docs/system.md DESTINATION ${CMAKE_INSTALL_DOCDIR})
