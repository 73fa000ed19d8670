# Check suites of the daemon runtime (hdrac_runtime). The bus suite uses real LCM inside a private
# network namespace on its own port.
add_executable(test_runtime test_runtime.cpp ${CMAKE_SOURCE_DIR}/tests/support/alloc_count.c)
target_include_directories(test_runtime PRIVATE ${CMAKE_SOURCE_DIR}/tests/support)
target_link_libraries(test_runtime PRIVATE hdrac_runtime PkgConfig::CHECK)
hdrac_check_suites(test_runtime cli rate_loop rate_loop_sim phase_lock queue codec udpm memory)

# shutdown and bus hold waits to wall-clock bounds (hdrac_ck_assert_bound): label realtime, so they run in
# the serial phase of make test, under rt-evidence.
hdrac_rt_evidence(rt test_runtime.shutdown)
add_test(NAME test_runtime.shutdown COMMAND ${rt} $<TARGET_FILE:test_runtime>)
set_tests_properties(test_runtime.shutdown PROPERTIES ENVIRONMENT "CK_RUN_SUITE=shutdown" LABELS "unit;realtime"
  TIMEOUT 120)
hdrac_next_port(port)
hdrac_rt_evidence(rt test_runtime.bus)
add_test(NAME test_runtime.bus COMMAND ${rt} ${HDRAC_NETNS_RUN} $<TARGET_FILE:test_runtime>)
set_tests_properties(test_runtime.bus PROPERTIES ENVIRONMENT
  "CK_RUN_SUITE=bus;HDRAC_TEST_LCM_URL=udpm://239.255.76.67:${port}?ttl=0" LABELS "unit;lcm;realtime" TIMEOUT 240)

# udpm_receiver beside LCM's own receiver, on real sockets: no wall-clock bound, so not labelled realtime.
hdrac_next_port(port)
add_test(NAME test_runtime.udpm_lcm COMMAND ${HDRAC_NETNS_RUN} $<TARGET_FILE:test_runtime>)
set_tests_properties(test_runtime.udpm_lcm PROPERTIES ENVIRONMENT
  "CK_RUN_SUITE=udpm_lcm;HDRAC_TEST_LCM_URL=udpm://239.255.76.67:${port}?ttl=0" LABELS "unit;lcm" TIMEOUT 120)

# hdrac's udpm sender beside LCM's, and heard by LCM's receiver; Bus over both transports. No wall-clock bound.
foreach(suite udpm_sender transport)
  hdrac_next_port(port)
  add_test(NAME test_runtime.${suite} COMMAND ${HDRAC_NETNS_RUN} $<TARGET_FILE:test_runtime>)
  set_tests_properties(test_runtime.${suite} PROPERTIES ENVIRONMENT
    "CK_RUN_SUITE=${suite};HDRAC_TEST_LCM_URL=udpm://239.255.76.67:${port}?ttl=0" LABELS "unit;lcm" TIMEOUT 120)
endforeach()

# The udpm receiver's C API from C (the library busrecv.py loads).
add_executable(test_udpm_c test_udpm_c.c)
target_link_libraries(test_udpm_c PRIVATE hdrac_udpm_c PkgConfig::CHECK)
hdrac_check_suites(test_udpm_c udpm_c)
