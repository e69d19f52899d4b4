# cdhd_remote: slave-robot mapper, simulated slave robot, virtual-environment renderer.
cdhd_add_module(cdhd_remote DEPS cdhd_common)
