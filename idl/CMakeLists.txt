# cdhd_idl: DDS types, generated at build time by fastddsgen (never committed).
add_library(cdhd_idl INTERFACE)
