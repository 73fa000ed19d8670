add_executable(test_robot_model test_robot_model.c)
target_link_libraries(test_robot_model PRIVATE hdrac_robot PkgConfig::CHECK m)
set_target_properties(test_robot_model PROPERTIES LINKER_LANGUAGE CXX)
hdrac_check_suites(test_robot_model load kinematics singularity dynamics)
foreach(robot ur5 panda)
  hdrac_robot_check_suites(test_robot_model ${robot} load kinematics singularity dynamics)
endforeach()

# The model against Pinocchio on every robot of robot/ (label unit). Pinocchio lives in the test venv
# (.venv-test, made by scripts/bootstrap.sh --test-venv, which scripts/test.sh runs first).
add_test(NAME robot.pinocchio COMMAND ${CMAKE_SOURCE_DIR}/.venv-test/bin/python ${CMAKE_CURRENT_SOURCE_DIR}/test_pinocchio.py
  $<TARGET_FILE:hdrac_robot_c> ${CMAKE_SOURCE_DIR}/robot/puma560.urdf ${CMAKE_SOURCE_DIR}/robot/ur5.urdf
  ${CMAKE_SOURCE_DIR}/robot/panda.urdf)
set_tests_properties(robot.pinocchio PROPERTIES LABELS unit TIMEOUT 300)
