# cdhd_master: the master-side haptic process on the device PC.
cdhd_add_module(cdhd_master DEPS cdhd_device cdhd_common)
