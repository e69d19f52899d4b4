# cdhd_master: the master-side haptic process on the device PC.
cdhd_add_module(cdhd_master DEPS cdhd_device cdhd_dds)

# cdhd-master: the haptic process (loop thread, device backend, DDS edge).
add_executable(cdhd-master apps/cdhd_master.cpp)
target_link_libraries(cdhd-master PRIVATE cdhd_master CLI11::CLI11 nlohmann_json::nlohmann_json)

install(TARGETS cdhd-master RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# cdhd-launch: the whole system from deploy/system/system.yaml (docs/system.md).
add_executable(cdhd-launch apps/cdhd_launch.cpp)
target_link_libraries(cdhd-launch PRIVATE cdhd_dds CLI11::CLI11 nlohmann_json::nlohmann_json
                                          yaml-cpp)
install(TARGETS cdhd-launch RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY ${CDHD_SOURCE_DIR}/deploy/system ${CDHD_SOURCE_DIR}/deploy/systemd
        DESTINATION ${CMAKE_INSTALL_DATADIR}/cdhd)
install(FILES ${CDHD_SOURCE_DIR}/docs/system.md DESTINATION ${CMAKE_INSTALL_DOCDIR})
