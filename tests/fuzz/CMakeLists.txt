# libFuzzer targets (tests/fuzz/fuzz_*.cpp): built only in a separate clang build configured
# with -DCDHD_FUZZ=ON by tests/tool/check_fuzz.sh (the main g++ build never sees them).
# Every library of that build carries -fsanitize=address,undefined and the fuzzer's coverage
# instrumentation (-fsanitize=fuzzer-no-link, set by the script); the targets link
# -fsanitize=fuzzer (libFuzzer's main).
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "CDHD_FUZZ needs clang (libFuzzer): configure with CMAKE_CXX_COMPILER=clang++")
endif()
file(GLOB fuzz_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp)
set(CDHD_FUZZ_TARGETS)
foreach(src ${fuzz_sources})
  get_filename_component(stem ${src} NAME_WE)
  add_executable(${stem} ${src})
  target_link_libraries(${stem} PRIVATE cdhd_master cdhd_remote cdhd_device cdhd_dds)
  target_compile_definitions(${stem} PRIVATE CDHD_SOURCE_DIR="${CDHD_SOURCE_DIR}")
  target_link_options(${stem} PRIVATE -fsanitize=fuzzer)
  list(APPEND CDHD_FUZZ_TARGETS ${stem})
endforeach()
# Writes the serialised sample seeds of tests/fuzz/corpus/ (run once; the corpus is kept).
add_executable(fuzz-make-seeds make_seeds.cpp)
target_link_libraries(fuzz-make-seeds PRIVATE cdhd_dds)
add_custom_target(cdhd_fuzz DEPENDS ${CDHD_FUZZ_TARGETS} fuzz-make-seeds)
