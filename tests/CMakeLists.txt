find_package(GTest REQUIRED)
find_package(benchmark REQUIRED)
include(GoogleTest)

# Allocation trap: replaces global operator new/delete for the test binaries that link it.
add_library(cdhd_alloc_trap STATIC support/alloc_trap.cpp)
target_include_directories(cdhd_alloc_trap PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support)

# Sanitizer build (CDHD_SANITIZE): every test, and every process a test starts, runs with the
# suppressions of tests/sanitizer (vendor defects only, each named there), stops at the first
# report of any of the three sanitizers (exit status 1) and writes the report to a file of
# <build>/sanitizer-reports/ (not stderr: a script test's children write to logs nobody
# reads), which deploy/test_sanitize.sh prints and counts as a failure.
set(CDHD_SANITIZER_ENV)
if(CDHD_SANITIZE)
  set(supp ${CMAKE_CURRENT_SOURCE_DIR}/sanitizer)
  set(reports ${CMAKE_BINARY_DIR}/sanitizer-reports)
  file(MAKE_DIRECTORY ${reports})
  set(CDHD_SANITIZER_ENV
      "ASAN_OPTIONS=suppressions=${supp}/asan.supp:detect_leaks=1:log_path=${reports}/asan:log_exe_name=1"
      "LSAN_OPTIONS=suppressions=${supp}/lsan.supp"
      "UBSAN_OPTIONS=suppressions=${supp}/ubsan.supp:print_stacktrace=1:halt_on_error=1:log_path=${reports}/ubsan:log_exe_name=1")
  # The discovered GoogleTest cases get it after their discovery (a list cannot pass through
  # gtest_discover_tests' PROPERTIES): a file CTest includes after the suites' own.
  set(CDHD_SANITIZER_ENV_FILE ${CMAKE_CURRENT_BINARY_DIR}/sanitizer_env.cmake)
endif()

# One GoogleTest binary per module: tests/<module>/*.cpp (base, dds, device, master, remote).
function(cdhd_add_test_suite name)
  cmake_parse_arguments(ARG "" "" "DEPS;PROPERTIES" ${ARGN})
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${name}/*.cpp)
  if(NOT sources)
    return()
  endif()
  add_executable(cdhd_${name}_tests ${sources})
  target_link_libraries(cdhd_${name}_tests PRIVATE ${ARG_DEPS} cdhd_alloc_trap GTest::gtest_main)
  target_compile_definitions(cdhd_${name}_tests PRIVATE
    CDHD_SOURCE_DIR="${CDHD_SOURCE_DIR}" CDHD_BINARY_DIR="${CMAKE_BINARY_DIR}")
  gtest_discover_tests(cdhd_${name}_tests DISCOVERY_TIMEOUT 60
                       WORKING_DIRECTORY ${CMAKE_BINARY_DIR} PROPERTIES TIMEOUT 300
                       ${ARG_PROPERTIES})
  if(CDHD_SANITIZE)
    set_property(GLOBAL APPEND PROPERTY CDHD_GTEST_LISTS cdhd_${name}_tests_TESTS)
  endif()
endfunction()

cdhd_add_test_suite(base DEPS cdhd_base)
cdhd_add_test_suite(device DEPS cdhd_device)
# Stale Fast DDS shared-memory segments (left by a killed process) can block DDS tests:
# clean them once before the suites that use DDS (fixture `fastdds_shm`).
find_program(FASTDDS_CLI fastdds)
set(CDHD_DDS_TEST_PROPERTIES)
if(FASTDDS_CLI)
  add_test(NAME fastdds_shm_clean COMMAND ${FASTDDS_CLI} shm clean)
  set_tests_properties(fastdds_shm_clean PROPERTIES FIXTURES_SETUP fastdds_shm)
  set(CDHD_DDS_TEST_PROPERTIES FIXTURES_REQUIRED fastdds_shm)
endif()
cdhd_add_test_suite(dds DEPS cdhd_dds cdhd_remote PROPERTIES ${CDHD_DDS_TEST_PROPERTIES})
cdhd_add_test_suite(remote DEPS cdhd_remote cdhd_monitor PROPERTIES ${CDHD_DDS_TEST_PROPERTIES})
if(TARGET cdhd_remote_tests)
  # The virtual environment's CLI tests start the executable.
  add_dependencies(cdhd_remote_tests cdhd-virtual-env)
endif()
# The whole-system launcher's library (common/system): spec, supervision, fault plan, report.
cdhd_add_test_suite(system DEPS cdhd_system)
if(TARGET cdhd_system_tests)
  add_dependencies(cdhd_system_tests cdhd-launch)  # the command-line tests run it
endif()
cdhd_add_test_suite(master DEPS cdhd_master cdhd_remote nlohmann_json::nlohmann_json)
if(TARGET cdhd_master_tests)
  # The multi-process tests spawn these executables from CDHD_BINARY_DIR.
  add_dependencies(cdhd_master_tests cdhd-master cdhd-echo)
endif()

# Benchmarks: one binary per tests/bench/bench_*.cpp (Google Benchmark). ctest runs each
# only briefly, to check that it times what it says (cdhd_benches), never its speed.
file(GLOB bench_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench/bench_*.cpp)
set(bench_binaries)
foreach(src ${bench_sources})
  get_filename_component(stem ${src} NAME_WE)
  add_executable(cdhd_${stem} ${src})
  target_link_libraries(cdhd_${stem} PRIVATE cdhd_master cdhd_remote benchmark::benchmark)
  target_compile_definitions(cdhd_${stem} PRIVATE CDHD_SOURCE_DIR="${CDHD_SOURCE_DIR}")
  list(APPEND bench_binaries $<TARGET_FILE:cdhd_${stem}>)
endforeach()
add_test(NAME cdhd_benches COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tool/check_benches.sh
                                   ${bench_binaries})
set_tests_properties(cdhd_benches PROPERTIES TIMEOUT 300 RUN_SERIAL TRUE)

# The DDS suite starts the cdhd-echo executable as a separate process.
if(TARGET cdhd_dds_tests AND TARGET cdhd-echo)
  add_dependencies(cdhd_dds_tests cdhd-echo)
endif()

# The `cdhd` tool end to end.
add_test(NAME cdhd_model_cli COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tool/check_model_cli.sh $<TARGET_FILE:cdhd>)
add_test(NAME cdhd_workspace_cli COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tool/check_workspace_cli.sh $<TARGET_FILE:cdhd>)
add_test(NAME cdhd_workspace_pictures COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tool/check_workspace_pictures.sh $<TARGET_FILE:cdhd>)
set_tests_properties(cdhd_workspace_pictures PROPERTIES SKIP_RETURN_CODE 77)

# CAN: cdhd-master against cdhd-drive-sim over CAN-over-UDP; the drives react to a killed or
# frozen master on their own (docs/can.md).
if(TARGET cdhd-master AND TARGET cdhd-drive-sim)
  add_test(NAME cdhd_can_master_loss COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tool/check_can_master_loss.sh
           $<TARGET_FILE:cdhd-drive-sim> $<TARGET_FILE:cdhd-master> ${CDHD_SOURCE_DIR}/deploy/configs/can_master.yaml)
  set_tests_properties(cdhd_can_master_loss PROPERTIES TIMEOUT 120)
  # SIGUSR1 switches the master's CAN bus log on and off (candump -l lines, then none).
  add_test(NAME cdhd_can_bus_log_switch COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tool/check_can_bus_log_switch.sh
           $<TARGET_FILE:cdhd-drive-sim> $<TARGET_FILE:cdhd-master> ${CDHD_SOURCE_DIR}/deploy/configs/can_master.yaml)
  set_tests_properties(cdhd_can_bus_log_switch PROPERTIES TIMEOUT 90)
  # A 5 ms freeze of the drives is held (t_min, then fade in), an 80 ms one is a FAULT.
  add_test(NAME cdhd_can_tpdo_gap COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tool/check_can_tpdo_gap.sh
           $<TARGET_FILE:cdhd-drive-sim> $<TARGET_FILE:cdhd-master> ${CDHD_SOURCE_DIR}/deploy/configs/can_master.yaml)
  set_tests_properties(cdhd_can_tpdo_gap PROPERTIES TIMEOUT 120 SKIP_RETURN_CODE 77)
endif()

# The layering and the install tree.
add_test(NAME cdhd_layering COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tool/check_layering.sh
         $<TARGET_FILE:cdhd> $<TARGET_FILE:cdhd-master> $<TARGET_FILE:cdhd_model>
         $<TARGET_FILE:cdhd_drives>)
add_test(NAME cdhd_install COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tool/check_install.sh ${CMAKE_BINARY_DIR})
add_test(NAME cdhd_doc_links COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tool/check_doc_links.sh ${CDHD_SOURCE_DIR})
add_test(NAME cdhd_format COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tool/check_format.sh ${CDHD_SOURCE_DIR})

# Transport and liveliness across processes (cdhd-master + cdhd-echo; docs/dds.md).
if(TARGET cdhd-master AND TARGET cdhd-echo)
  add_test(NAME cdhd_echo_cli COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tool/check_echo_cli.sh $<TARGET_FILE:cdhd-echo>)
  add_test(NAME cdhd_dds_frozen_peer COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tool/check_dds_freeze.sh ${CMAKE_BINARY_DIR} ${CDHD_SOURCE_DIR})
  add_test(NAME cdhd_dds_restarted_source COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tool/check_dds_restart.sh ${CMAKE_BINARY_DIR} cdhd.participant.loopback cdhd.participant)
  add_test(NAME cdhd_echo_master_loss COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tool/check_echo_master_loss.sh ${CMAKE_BINARY_DIR})
  add_test(NAME cdhd_dds_rejoin COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tool/check_dds_rejoin.sh ${CMAKE_BINARY_DIR} ${CDHD_SOURCE_DIR})
  # cdhd-echo started and stopped 9 times (duration, SIGTERM, SIGINT, master frozen): exit 0.
  add_test(NAME cdhd_echo_shutdown COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tool/check_echo_shutdown.sh ${CMAKE_BINARY_DIR})
  set_tests_properties(cdhd_dds_frozen_peer cdhd_dds_restarted_source cdhd_echo_master_loss
                       cdhd_dds_rejoin cdhd_echo_shutdown
                       PROPERTIES TIMEOUT 120 RUN_SERIAL TRUE ${CDHD_DDS_TEST_PROPERTIES})
endif()
# A hostile or duplicated servo_cf writer (cdhd-wire-fault) beside cdhd-echo: bounded memory
# under a 60 s random-id flood, no force step from a second writer of source 1 (also under
# DDS Security); docs/dds.md "A hostile or duplicated writer".
if(TARGET cdhd-master AND TARGET cdhd-echo AND TARGET cdhd-wire-fault)
  foreach(mode flood duplicate duplicate-secure)
    string(REPLACE "-" "_" name "cdhd_wire_${mode}")
    add_test(NAME ${name} COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tool/check_wire_faults.sh
                                  ${CMAKE_BINARY_DIR} ${CDHD_SOURCE_DIR} ${mode})
  endforeach()
  # A session the machine starved is repeated (at most 3), then skipped (77).
  set_tests_properties(cdhd_wire_duplicate cdhd_wire_duplicate_secure
                       PROPERTIES TIMEOUT 180 RUN_SERIAL TRUE SKIP_RETURN_CODE 77
                                  ${CDHD_DDS_TEST_PROPERTIES})
  set_tests_properties(cdhd_wire_flood PROPERTIES TIMEOUT 420 RUN_SERIAL TRUE SKIP_RETURN_CODE 77
                                                  ${CDHD_DDS_TEST_PROPERTIES})
endif()
# cdhd-bench over each path (echo, env, mapper -> robot) with the ddsperf floor: the summary
# and CSVs are consistent (docs/dds.md).
if(TARGET cdhd-bench)
  add_test(NAME cdhd_bench COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tool/check_bench.sh $<TARGET_FILE:cdhd-bench>)
  set_tests_properties(cdhd_bench PROPERTIES TIMEOUT 150 RUN_SERIAL TRUE ${CDHD_DDS_TEST_PROPERTIES})
endif()
# The one start-up layer from outside: exit codes, "did you mean", unknown config keys, --help,
# --version, --device-name / --domain / --profile / CDHD_DOMAIN on every node (docs/config.md).
if(TARGET cdhd-topic AND TARGET cdhd-master AND TARGET cdhd-echo AND TARGET cdhd-bench)
  add_test(NAME cdhd_startup COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tool/check_startup.sh
                                     ${CMAKE_BINARY_DIR} ${CDHD_SOURCE_DIR})
  set_tests_properties(cdhd_startup PROPERTIES TIMEOUT 300 ${CDHD_DDS_TEST_PROPERTIES})
endif()
# The topic tools and the state console against a real master and echo (docs/tools.md).
if(TARGET cdhd-topic AND TARGET cdhd-master AND TARGET cdhd-echo)
  add_test(NAME cdhd_topic_tools COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tool/check_topic_tools.sh ${CMAKE_BINARY_DIR})
  set_tests_properties(cdhd_topic_tools PROPERTIES TIMEOUT 180 ${CDHD_DDS_TEST_PROPERTIES})
endif()
# Builds the three examples against the install tree: minutes on a cold ccache and a busy
# machine, ~30 s warm.
set_tests_properties(cdhd_install PROPERTIES TIMEOUT 600)

# The systemd units of deploy/systemd (systemd-analyze verify when installed).
add_test(NAME cdhd_systemd_units COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tool/check_systemd_units.sh
                                         ${CDHD_SOURCE_DIR})

# The whole system: cdhd-launch runs deploy/system/system.yaml (master, mapper, robot
# simulator, virtual environment, echo) and the test asserts its report (docs/system.md).
if(TARGET cdhd-launch AND TARGET cdhd-master)
  add_test(NAME cdhd_system COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tool/check_system.sh
                                    ${CMAKE_BINARY_DIR} ${CDHD_SOURCE_DIR})
  set_tests_properties(cdhd_system PROPERTIES TIMEOUT 300 RUN_SERIAL TRUE
                                              ${CDHD_DDS_TEST_PROPERTIES})
  # Whole-system faults (docs/system.md "Faults"): kill -9 each remote node in contact and
  # restart it; SIGSTOP every node, the master too, for 0.1 / 1 / 5 s; packet loss 1 / 10 /
  # 30 % (CDHD_LONG_TESTS=1: also 50 %); stale shared memory after a SIGKILL.
  add_test(NAME cdhd_system_kill COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tool/check_system_faults.sh
                                         ${CMAKE_BINARY_DIR} ${CDHD_SOURCE_DIR} kill)
  add_test(NAME cdhd_system_freeze COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tool/check_system_faults.sh
                                           ${CMAKE_BINARY_DIR} ${CDHD_SOURCE_DIR} freeze)
  add_test(NAME cdhd_system_loss COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tool/check_system_loss.sh
                                         ${CMAKE_BINARY_DIR} ${CDHD_SOURCE_DIR})
  add_test(NAME cdhd_system_shm COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tool/check_system_shm.sh
                                        ${CMAKE_BINARY_DIR} ${CDHD_SOURCE_DIR})
  # The two wire faults (a second writer of a source id, a flood of random ids) as processes
  # of a plan (deploy/system/faults_wire.yaml, cdhd-wire-fault).
  add_test(NAME cdhd_system_wire COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tool/check_system_wire.sh
                                         ${CMAKE_BINARY_DIR} ${CDHD_SOURCE_DIR})
  set_tests_properties(cdhd_system_kill cdhd_system_freeze cdhd_system_loss cdhd_system_shm
                       cdhd_system_wire PROPERTIES TIMEOUT 300 RUN_SERIAL TRUE ${CDHD_DDS_TEST_PROPERTIES})
endif()
add_test(NAME cdhd_master_cli COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tool/check_master_cli.sh $<TARGET_FILE:cdhd-master>)
# The master's summary, verdict against its budgets (exit 4), warnings and the wrong-unit
# warnings of the CLIs (docs/master.md).
if(TARGET cdhd-master AND TARGET cdhd-echo AND TARGET cdhd)
  add_test(NAME cdhd_master_summary COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tool/check_master_summary.sh ${CMAKE_BINARY_DIR})
  set_tests_properties(cdhd_master_summary PROPERTIES TIMEOUT 120 ${CDHD_DDS_TEST_PROPERTIES})
endif()

# The monitor page in headless Chromium against the simulated system (tests/tool).
if(TARGET cdhd-monitor AND TARGET cdhd-master AND TARGET cdhd-echo)
  add_test(NAME cdhd_monitor_browser COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tool/check_monitor_browser.sh ${CMAKE_BINARY_DIR})
  set_tests_properties(cdhd_monitor_browser PROPERTIES TIMEOUT 180 RUN_SERIAL TRUE SKIP_RETURN_CODE 77)
  add_dependencies(cdhd_remote_tests cdhd-monitor)
endif()

# cdhd-mapper and cdhd-robot-sim as processes: CLI, config errors, loopback, clean exits
# (docs/remote.md).
if(TARGET cdhd-mapper AND TARGET cdhd-robot-sim)
  add_test(NAME cdhd_mapper_robot COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tool/check_mapper_robot.sh
           ${CMAKE_BINARY_DIR} ${CDHD_SOURCE_DIR})
  set_tests_properties(cdhd_mapper_robot PROPERTIES TIMEOUT 120 ${CDHD_DDS_TEST_PROPERTIES})
endif()

# DDS Security (deploy/security/make_security.sh, docs/security.md): cdhd-dds-probe plays the
# intruders (no credentials, no permission, expired certificate, forged permissions) and the
# console against a secure cdhd-master + cdhd-echo.
add_executable(cdhd-dds-probe security/cdhd_dds_probe.cpp)
target_link_libraries(cdhd-dds-probe PRIVATE cdhd_dds CLI11::CLI11)
if(TARGET cdhd-master AND TARGET cdhd-echo)
  add_dependencies(cdhd-dds-probe cdhd-master cdhd-echo)
  add_test(NAME cdhd_dds_security COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tool/check_security.sh
           ${CMAKE_BINARY_DIR} ${CDHD_SOURCE_DIR})
  set_tests_properties(cdhd_dds_security PROPERTIES TIMEOUT 150 RUN_SERIAL TRUE
                       ${CDHD_DDS_TEST_PROPERTIES})
  # Two hosts: network namespaces and a veth pair (root; skipped otherwise, exit 77).
  add_test(NAME cdhd_two_hosts COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tool/check_two_hosts.sh
           ${CMAKE_BINARY_DIR} ${CDHD_SOURCE_DIR})
  set_tests_properties(cdhd_two_hosts PROPERTIES TIMEOUT 150 RUN_SERIAL TRUE SKIP_RETURN_CODE 77)
endif()

# libFuzzer targets (tests/fuzz): a separate clang build, never part of this one.
option(CDHD_FUZZ "Build the libFuzzer targets (clang only; tests/tool/check_fuzz.sh)" OFF)
if(CDHD_FUZZ)
  add_subdirectory(fuzz)
else()
  # Opt-in (-DCDHD_FUZZ_TESTS=ON): in this (g++) build's tests, the clang build in
  # <build>/fuzz (fixture cdhd_fuzz_build, configure + build only: the whole stack again with
  # ASan/UBSan, too long for the default test command on a 2-core machine), then a 10 s smoke
  # run per target (cdhd_fuzz_<target>). The bounded run of 20 s per target:
  # tests/tool/check_fuzz.sh SRC DIR 20.
  option(CDHD_FUZZ_TESTS "Run the libFuzzer smoke tests from this build's ctest" OFF)
  find_program(CDHD_CLANGXX clang++)
  if(CDHD_CLANGXX AND CDHD_FUZZ_TESTS)
    add_test(NAME cdhd_fuzz_build COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tool/check_fuzz.sh
             ${CDHD_SOURCE_DIR} ${CMAKE_BINARY_DIR}/fuzz 0)
    set_tests_properties(cdhd_fuzz_build PROPERTIES TIMEOUT 3600 FIXTURES_SETUP cdhd_fuzz
                         LABELS fuzz)
    file(GLOB fuzz_targets CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/fuzz_*.cpp)
    foreach(src ${fuzz_targets})
      get_filename_component(target ${src} NAME_WE)
      add_test(NAME cdhd_${target} COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tool/check_fuzz.sh
               ${CDHD_SOURCE_DIR} ${CMAKE_BINARY_DIR}/fuzz 10 ${target})
      set_tests_properties(cdhd_${target} PROPERTIES TIMEOUT 120 FIXTURES_REQUIRED cdhd_fuzz
                           LABELS fuzz ENVIRONMENT CDHD_FUZZ_RUN_ONLY=1)
    endforeach()
  endif()
endif()

# The sanitizer environment on every test (above): the script tests here, the GoogleTest
# cases from the file CTest includes after their discovery.
if(CDHD_SANITIZE)
  get_property(script_tests DIRECTORY PROPERTY TESTS)
  set_property(TEST ${script_tests} APPEND PROPERTY ENVIRONMENT ${CDHD_SANITIZER_ENV})
  get_property(gtest_lists GLOBAL PROPERTY CDHD_GTEST_LISTS)
  set(env_file "")
  foreach(list ${gtest_lists})
    string(APPEND env_file "if(DEFINED ${list})\n  set_tests_properties(\${${list}} PROPERTIES ENVIRONMENT \"${CDHD_SANITIZER_ENV}\")\nendif()\n")
  endforeach()
  file(WRITE ${CDHD_SANITIZER_ENV_FILE} "${env_file}")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${CDHD_SANITIZER_ENV_FILE})
endif()
