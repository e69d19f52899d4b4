# cdhd_drives: the CAN bus layer, CANopen CiA 301/402, the `can` backend (CanDevice) and the
# CiA 402 drive simulator (docs/can.md). The bus and CANopen need the real-time base only;
# CanDevice needs the model (IPK of the calibration pose, DPK of the homing) and the Device
# contract; the drive simulator needs the simulated device for its operator's hand.
cdhd_add_module(cdhd_drives DEPS cdhd_model cdhd_sim_device)
