cdhd_add_module(cdhd_dds DEPS cdhd_base fastrtps fastcdr cdhd_idl)

# cdhd-topic: topic tools (list, echo, hz, info) and the state console (docs/tools.md). Built
# next to the `cdhd` model tool, which runs it for `cdhd topic ...` / `cdhd state ...` (the
# model tool itself links no DDS).
add_executable(cdhd-topic apps/cdhd_topic.cpp)
target_link_libraries(cdhd-topic PRIVATE cdhd_dds CLI11::CLI11 nlohmann_json::nlohmann_json)
set_target_properties(cdhd-topic PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/device)
install(TARGETS cdhd-topic RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
