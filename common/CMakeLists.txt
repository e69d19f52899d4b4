# Two libraries:
# - cdhd_base: the real-time base, no DDS (clocks, histograms, lock-free buffers, the loop
#   thread, real-time set-up, signals, config errors and checks, the deploy directory, the
#   plain message vocabulary). device/ depends on this only.
# - cdhd_dds: the DDS layer on top of it (participants from XML profiles, typed writers and
#   readers, the one conversion between plain messages and the generated IDL types).
add_subdirectory(base)
add_subdirectory(dds)
