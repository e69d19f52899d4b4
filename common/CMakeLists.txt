# Three libraries:
# - cdhd_base: the real-time base, no DDS (clocks, histograms, lock-free buffers, the loop
#   thread, real-time set-up, signals, config errors and checks, the deploy directory, the
#   plain message vocabulary). device/ depends on this only.
# - cdhd_dds: the DDS layer on top of it (participants from XML profiles, typed writers and
#   readers, the one conversion between plain messages and the generated IDL types).
# - cdhd_system: the whole-system launcher (system/, cdhd-launch) on top of both: it starts,
#   watches and faults the nodes as processes and reads their status topics, so it needs the
#   DDS layer and nothing of device/, master/ or remote/.
add_subdirectory(base)
add_subdirectory(dds)
add_subdirectory(system)
