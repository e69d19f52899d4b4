# cdhd_sim_device: the quasi-static simulated device (backend `sim`): the model run as a device
# (IPK lengths of a scripted pose, the statics' rendered wrench, injected faults). Below the
# drives because the CiA 402 drive simulator moves its operator's hand with it.
cdhd_add_module(cdhd_sim_device DEPS cdhd_model)
