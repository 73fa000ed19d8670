# One ctest entry per Check suite (CK_RUN_SUITE), LCM tests inside a private network namespace
# (netns-run), a port per test (hdrac_next_port), real-time tests beside a record of the machine's stalls
# (rt-evidence).
set(HDRAC_NETNS_RUN ${CMAKE_CURRENT_SOURCE_DIR}/netns-run)
set(HDRAC_CHECK_SELECTION ${CMAKE_CURRENT_SOURCE_DIR}/support/check-selection.sh)
set_property(GLOBAL PROPERTY HDRAC_PORT 17700)

# hdrac_next_port(VAR): a distinct LCM port for each test, so parallel ctest runs do not cross.
function(hdrac_next_port var)
  get_property(p GLOBAL PROPERTY HDRAC_PORT)
  math(EXPR n "${p} + 1")
  set_property(GLOBAL PROPERTY HDRAC_PORT ${n})
  set(${var} ${p} PARENT_SCOPE)
endfunction()

# Every Check program runs its suites through hdrac_check_main (support/check_main.h): a selection that
# runs no test fails.
add_library(hdrac_check_main STATIC support/check_main.c support/rt_bound.c)
target_include_directories(hdrac_check_main PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_link_libraries(hdrac_check_main PUBLIC PkgConfig::CHECK)

# hdrac_check_suites(TARGET SUITE...): links TARGET with hdrac_check_main; one ctest entry "TARGET.SUITE" per
# Check suite of TARGET, and "TARGET.selection": a suite, a case or a tag that names nothing fails.
function(hdrac_check_suites target)
  target_link_libraries(${target} PRIVATE hdrac_check_main)
  list(GET ARGN 0 first)
  add_test(NAME ${target}.selection COMMAND ${HDRAC_CHECK_SELECTION} $<TARGET_FILE:${target}> ${first})
  set_tests_properties(${target}.selection PROPERTIES LABELS unit TIMEOUT 60)
  foreach(suite ${ARGN})
    add_test(NAME ${target}.${suite} COMMAND ${target})
    set_tests_properties(${target}.${suite} PROPERTIES ENVIRONMENT
      "CK_RUN_SUITE=${suite};HDRAC_URDF=${CMAKE_SOURCE_DIR}/robot/puma560.urdf;HDRAC_SOURCE_DIR=${CMAKE_SOURCE_DIR}"
      LABELS unit TIMEOUT 300)
  endforeach()
endfunction()

# Real-time tests: tests/rt-evidence runs each beside stall_probe (a thread per CPU at the daemons'
# SCHED_FIFO priority timing its own wake-ups), once, and holds each failed timing bound to the bound plus
# the time the machine stalled in its window; every bound that held only so goes to
# HDRAC_RT_EVIDENCE_REPORT, which scripts/test.sh prints. Lockstep tests are deterministic: never under it.
add_executable(stall_probe support/stall_probe.c)
target_link_libraries(stall_probe PRIVATE Threads::Threads)
set(HDRAC_RT_EVIDENCE_REPORT ${CMAKE_BINARY_DIR}/rt-evidence.jsonl)
set(HDRAC_RT_EVIDENCE_RUN ${CMAKE_CURRENT_SOURCE_DIR}/rt-evidence --probe $<TARGET_FILE:stall_probe>
  --report ${HDRAC_RT_EVIDENCE_REPORT})

# hdrac_rt_evidence(VAR NAME [OPTION...]): in VAR, the command prefix that runs the real-time test NAME under
# rt-evidence (OPTIONs are rt-evidence's, e.g. --fail-text "FAIL ").
function(hdrac_rt_evidence var name)
  set(${var} ${HDRAC_RT_EVIDENCE_RUN} --name ${name} ${ARGN} -- PARENT_SCOPE)
endfunction()

add_executable(check_bound_fixture support/check_bound_fixture.c)
target_link_libraries(check_bound_fixture PRIVATE hdrac_check_main)
add_test(NAME rt_evidence.rules COMMAND ${HDRAC_VENV}/bin/python ${CMAKE_CURRENT_SOURCE_DIR}/support/test_rtevidence.py)
set_tests_properties(rt_evidence.rules PROPERTIES LABELS unit TIMEOUT 120 ENVIRONMENT
  "HDRAC_STALL_PROBE=$<TARGET_FILE:stall_probe>;HDRAC_CHECK_BOUND_FIXTURE=$<TARGET_FILE:check_bound_fixture>;PYTHONDONTWRITEBYTECODE=1")

# hdrac_robot_check_suites(TARGET ROBOT SUITE...): "TARGET.ROBOT.SUITE" per suite, run on robot/ROBOT.urdf;
# links hdrac_check_main and adds "TARGET.selection" as hdrac_check_suites does.
function(hdrac_robot_check_suites target robot)
  target_link_libraries(${target} PRIVATE hdrac_check_main)
  if(NOT TEST ${target}.selection)
    list(GET ARGN 0 first)
    add_test(NAME ${target}.selection COMMAND ${HDRAC_CHECK_SELECTION} $<TARGET_FILE:${target}> ${first})
    set_tests_properties(${target}.selection PROPERTIES LABELS unit TIMEOUT 60)
  endif()
  foreach(suite ${ARGN})
    add_test(NAME ${target}.${robot}.${suite} COMMAND ${target})
    set_tests_properties(${target}.${robot}.${suite} PROPERTIES ENVIRONMENT
      "CK_RUN_SUITE=${suite};HDRAC_URDF=${CMAKE_SOURCE_DIR}/robot/${robot}.urdf;HDRAC_SOURCE_DIR=${CMAKE_SOURCE_DIR}"
      LABELS unit TIMEOUT 300)
  endforeach()
endfunction()

add_subdirectory(robot)
add_subdirectory(config)
add_subdirectory(controller)
add_subdirectory(runtime)
add_subdirectory(plant)
add_subdirectory(tools)
add_subdirectory(replay)
add_subdirectory(e2e)
add_subdirectory(faults)
