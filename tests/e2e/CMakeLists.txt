# End-to-end: real daemons over real LCM (inside tests/netns-run, a port each) with real hdrac-logger logs.
# The exit status decides (e2e.finish() exits 1 on a failed check, as does an exception), and any "FAIL "
# line fails the test too; a PASS_REGULAR_EXPRESSION would override the exit status.
set(E2E_PY ${HDRAC_VENV}/bin/python)

function(hdrac_e2e name script)
  hdrac_next_port(port)
  add_test(NAME e2e.${name} COMMAND ${HDRAC_NETNS_RUN} ${E2E_PY} ${CMAKE_CURRENT_SOURCE_DIR}/${script} ${ARGN})
  set_tests_properties(e2e.${name} PROPERTIES
    ENVIRONMENT "HDRAC_BUILD_DIR=${CMAKE_BINARY_DIR};HDRAC_LCM_URL=udpm://239.255.76.67:${port}?ttl=0;PYTHONDONTWRITEBYTECODE=1"
    LABELS e2e TIMEOUT 600 FAIL_REGULAR_EXPRESSION "FAIL ")
endfunction()

hdrac_e2e(example2_lockstep test_example2_lockstep.py)
hdrac_e2e(real_actuators test_real_actuators.py)
hdrac_e2e(realtime_1khz test_realtime.py --rate 1000 --duration 4)
hdrac_e2e(realtime_4khz test_realtime.py --rate 4000 --duration 3 --compare-lockstep)
hdrac_e2e(watchdog test_watchdog.py)
hdrac_e2e(target test_target.py)
hdrac_e2e(ur5_unreachable test_any_arm.py ur5-unreachable 6 unreachable)
hdrac_e2e(panda_unreachable test_any_arm.py panda-unreachable 7 unreachable --real)
hdrac_e2e(panda_selfmotion test_any_arm.py panda-selfmotion 7 selfmotion)
# real-time runs and wall-clock measurements: not beside other tests on 2 cores
set_tests_properties(e2e.realtime_1khz e2e.realtime_4khz e2e.watchdog e2e.target PROPERTIES RUN_SERIAL TRUE)
