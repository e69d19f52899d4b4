# cdhd_master: the master-side haptic process on the device PC.
cdhd_add_module(cdhd_master DEPS cdhd_device cdhd_dds)

# cdhd-master: the haptic process (loop thread, device backend, DDS edge).
add_executable(cdhd-master apps/cdhd_master.cpp)
target_link_libraries(cdhd-master PRIVATE cdhd_master CLI11::CLI11 nlohmann_json::nlohmann_json)

install(TARGETS cdhd-master RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY ${CDHD_SOURCE_DIR}/deploy/systemd DESTINATION ${CMAKE_INSTALL_DATADIR}/cdhd)
