# cdhd_remote: slave-robot mapper, simulated slave robot, virtual-environment renderer,
# and the minimal echo force source.
cdhd_add_module(cdhd_remote DEPS cdhd_dds)

# cdhd-echo: test force source / round-trip peer.
add_executable(cdhd-echo apps/cdhd_echo.cpp)
target_link_libraries(cdhd-echo PRIVATE cdhd_remote CLI11::CLI11)

install(TARGETS cdhd-echo RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
