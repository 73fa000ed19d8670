# One ctest entry per Check suite (CK_RUN_SUITE), LCM tests inside a private network namespace
# (netns-run), a port per test (hdrac_next_port).
set(HDRAC_NETNS_RUN ${CMAKE_CURRENT_SOURCE_DIR}/netns-run)
set_property(GLOBAL PROPERTY HDRAC_PORT 17700)

# hdrac_next_port(VAR): a distinct LCM port for each test, so parallel ctest runs do not cross.
function(hdrac_next_port var)
  get_property(p GLOBAL PROPERTY HDRAC_PORT)
  math(EXPR n "${p} + 1")
  set_property(GLOBAL PROPERTY HDRAC_PORT ${n})
  set(${var} ${p} PARENT_SCOPE)
endfunction()

# hdrac_check_suites(TARGET SUITE...): one ctest entry "TARGET.SUITE" per Check suite of TARGET.
function(hdrac_check_suites target)
  foreach(suite ${ARGN})
    add_test(NAME ${target}.${suite} COMMAND ${target})
    set_tests_properties(${target}.${suite} PROPERTIES ENVIRONMENT
      "CK_RUN_SUITE=${suite};HDRAC_URDF=${CMAKE_SOURCE_DIR}/robot/puma560.urdf;HDRAC_SOURCE_DIR=${CMAKE_SOURCE_DIR}"
      LABELS unit TIMEOUT 300)
  endforeach()
endfunction()

# hdrac_robot_check_suites(TARGET ROBOT SUITE...): "TARGET.ROBOT.SUITE" per suite, run on robot/ROBOT.urdf.
function(hdrac_robot_check_suites target robot)
  foreach(suite ${ARGN})
    add_test(NAME ${target}.${robot}.${suite} COMMAND ${target})
    set_tests_properties(${target}.${robot}.${suite} PROPERTIES ENVIRONMENT
      "CK_RUN_SUITE=${suite};HDRAC_URDF=${CMAKE_SOURCE_DIR}/robot/${robot}.urdf;HDRAC_SOURCE_DIR=${CMAKE_SOURCE_DIR}"
      LABELS unit TIMEOUT 300)
  endforeach()
endfunction()

foreach(area robot config controller common plant daemon tools replay e2e faults)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${area}/CMakeLists.txt AND NOT area IN_LIST HDRAC_SKIP_ROOMS AND NOT area IN_LIST HDRAC_SKIP_TESTS)
    add_subdirectory(${area})
  endif()
endforeach()
