# End-to-end: real daemons over real LCM (inside tests/netns-run, a port each) with real hdrac-logger logs.
# The exit status decides (e2e.finish() exits 1 on a failed check or when no check ran, as does an
# exception), and any "FAIL " line fails the test too; a PASS_REGULAR_EXPRESSION would override the exit
# status. REALTIME tests run under tests/rt-evidence (label realtime), which applies the "FAIL " rule
# itself: a bound that held with the machine's stalls added leaves its FAIL line in the output.
set(E2E_PY ${HDRAC_VENV}/bin/python)

# hdrac_e2e(NAME SCRIPT [REALTIME] ARGS...)
function(hdrac_e2e name script)
  cmake_parse_arguments(E "REALTIME" "" "" ${ARGN})
  hdrac_next_port(port)
  set(cmd ${HDRAC_NETNS_RUN} ${E2E_PY} ${CMAKE_CURRENT_SOURCE_DIR}/${script} ${E_UNPARSED_ARGUMENTS})
  if(E_REALTIME)
    hdrac_rt_evidence(rt e2e.${name} --fail-text "FAIL ")
    add_test(NAME e2e.${name} COMMAND ${rt} ${cmd})
    set_tests_properties(e2e.${name} PROPERTIES LABELS "e2e;realtime")
  else()
    add_test(NAME e2e.${name} COMMAND ${cmd})
    set_tests_properties(e2e.${name} PROPERTIES LABELS e2e FAIL_REGULAR_EXPRESSION "FAIL ")
  endif()
  set_property(TEST e2e.${name} APPEND PROPERTY ENVIRONMENT
    "HDRAC_BUILD_DIR=${CMAKE_BINARY_DIR};HDRAC_LCM_URL=udpm://239.255.76.67:${port}?ttl=0;PYTHONDONTWRITEBYTECODE=1")
  set_tests_properties(e2e.${name} PROPERTIES TIMEOUT 600)
endfunction()

hdrac_e2e(example2_lockstep test_example2_lockstep.py)
hdrac_e2e(transports test_transports.py)
hdrac_e2e(example2_mujoco test_example2_mujoco.py)
hdrac_e2e(real_actuators test_real_actuators.py)
hdrac_e2e(paths test_paths.py)
hdrac_e2e(path_command test_path_command.py)
hdrac_e2e(pose_path_command test_pose_path_command.py)
hdrac_e2e(samples_path test_samples_path.py)
hdrac_e2e(panda_path test_panda_path.py)
hdrac_e2e(panda_pose_path test_panda_pose_path.py)
# 6 s: in lockstep HDRAC's wrist centre comes within 1 mm of its rest point after 3.1 s (0.32 mm at 4 s);
# a stall of the machine that brakes the plant delays the slide, which 4 s left under a second to absorb
hdrac_e2e(realtime_1khz test_realtime.py REALTIME --rate 1000 --duration 6)
hdrac_e2e(watchdog test_watchdog.py REALTIME)
hdrac_e2e(target test_target.py REALTIME)
hdrac_e2e(ur5_unreachable test_any_arm.py ur5-unreachable 6 unreachable)
hdrac_e2e(panda_unreachable test_any_arm.py panda-unreachable 7 unreachable --real)
hdrac_e2e(panda_selfmotion test_any_arm.py panda-selfmotion 7 selfmotion)
hdrac_e2e(ur5_unreachable_mujoco test_any_arm.py ur5-unreachable 6 unreachable --engine mujoco)
hdrac_e2e(panda_unreachable_mujoco test_any_arm.py panda-unreachable 7 unreachable --real --engine mujoco)
hdrac_e2e(panda_selfmotion_mujoco test_any_arm.py panda-selfmotion 7 selfmotion --engine mujoco)
# --actuators real and the payload, the same scenarios on ODE and on MuJoCo: the plant's counters and verdicts
hdrac_e2e(limits_engines test_limits_engines.py)
# real-time runs and wall-clock measurements: not beside other tests on 2 cores
set_tests_properties(e2e.realtime_1khz e2e.watchdog e2e.target PROPERTIES RUN_SERIAL TRUE)
# a small fixed-seed sweep: the verdicts and the oracle with numbers, on the arms robot/ ships
hdrac_e2e(sweep test_sweep.py)
# joint stops and the position bound on example-robot-data's z1 (the sweep's venv; scripts/test.sh installs it)
hdrac_e2e(joint_limits test_joint_limits.py)
