# Plant tests: Check suites of the ODE world and the plant (label unit), and end-to-end runs of
# hdrac-plant against a gravity-compensation test controller over real LCM in a private network namespace,
# one port per test (label e2e).
add_executable(test_plant_sim test_plant_sim.cpp)
target_link_libraries(test_plant_sim PRIVATE hdrac_plant_sim hdrac_config PkgConfig::CHECK PkgConfig::ODE)
hdrac_check_suites(test_plant_sim angles accuracy drift trajectory step_time initial features validate unbounded_limit joint_stops no_alloc
  validate_joints)
foreach(robot ur5 panda)
  hdrac_robot_check_suites(test_plant_sim ${robot} angles accuracy drift trajectory step_time features no_alloc
    validate_joints)
endforeach()

add_executable(plant_testctl plant_testctl.cpp ${CMAKE_SOURCE_DIR}/tests/support/rt_bound.c)
target_include_directories(plant_testctl PRIVATE ${CMAKE_SOURCE_DIR}/tests/support)
target_link_libraries(plant_testctl PRIVATE hdrac_runtime hdrac_robot)

# (the realtime_* cases run under tests/rt-evidence: plant_testctl and check_log.py mark their timing bounds)
foreach(case lockstep_determinism lockstep_resend_fault lockstep_drop_once validate_clip validate_reject realtime_stale realtime_rates realtime_logged lockstep_logged prefix cli)
  hdrac_next_port(port)
  set(rt "")
  set(labels e2e)
  set(timeout 120)
  if(case MATCHES "^realtime_")
    hdrac_rt_evidence(rt plant.e2e.${case})
    set(labels "e2e;realtime")
  endif()
  add_test(NAME plant.e2e.${case}
    COMMAND ${rt} ${HDRAC_NETNS_RUN} ${CMAKE_CURRENT_SOURCE_DIR}/e2e.sh ${case})
  set_tests_properties(plant.e2e.${case} PROPERTIES LABELS "${labels}" TIMEOUT ${timeout} ENVIRONMENT
    "PLANT=$<TARGET_FILE:hdrac-plant>;CTL=$<TARGET_FILE:plant_testctl>;SRC=${CMAKE_SOURCE_DIR};URL=udpm://239.255.76.67:${port}?ttl=0;WORK=${CMAKE_CURRENT_BINARY_DIR}/e2e/${case};HDRAC_BUILD_DIR=${CMAKE_BINARY_DIR};PYTHON=${HDRAC_VENV}/bin/python;LCMTYPES_PY=${CMAKE_BINARY_DIR}/lcmtypes")
endforeach()

add_executable(test_mujoco test_mujoco.cpp)
target_link_libraries(test_mujoco PRIVATE hdrac_plant_sim hdrac_config PkgConfig::CHECK hdrac::mujoco)
hdrac_check_suites(test_mujoco mujoco_mass mujoco_urdf mujoco_open_loop mujoco_payload mujoco_brake mujoco_bad_input mujoco_mjcf)

# The plant's C API (libhdrac_plant_c, what tools/hdrac agree loads): the payload on both engines.
add_executable(test_plant_c test_plant_c.c)
target_link_libraries(test_plant_c PRIVATE hdrac_plant_c PkgConfig::CHECK m)
target_include_directories(test_plant_c PRIVATE ${CMAKE_SOURCE_DIR}/plant/include)
hdrac_check_suites(test_plant_c plant_c_payload)
