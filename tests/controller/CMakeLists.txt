add_executable(test_controller_core test_controller_core.cpp ${CMAKE_SOURCE_DIR}/tests/support/alloc_count.c)
target_include_directories(test_controller_core PRIVATE ${CMAKE_SOURCE_DIR}/tests/support)
target_link_libraries(test_controller_core PRIVATE hdrac_control hdrac_config PkgConfig::CHECK m)
hdrac_check_suites(test_controller_core damping laws degenerate examples realtime errors limits singular)

add_executable(test_controller_core_c test_controller_core_c.c)
target_link_libraries(test_controller_core_c PRIVATE hdrac_control PkgConfig::CHECK m)
set_target_properties(test_controller_core_c PROPERTIES LINKER_LANGUAGE CXX)
hdrac_check_suites(test_controller_core_c c_api)

add_executable(test_state_gate test_state_gate.cpp ${CMAKE_SOURCE_DIR}/tests/support/alloc_count.c)
target_include_directories(test_state_gate PRIVATE ${CMAKE_SOURCE_DIR}/tests/support)
target_link_libraries(test_state_gate PRIVATE hdrac_state_gate PkgConfig::CHECK)
hdrac_check_suites(test_state_gate state_gate)

add_executable(test_controller_arm test_controller_arm.cpp ${CMAKE_SOURCE_DIR}/tests/support/alloc_count.c)
target_include_directories(test_controller_arm PRIVATE ${CMAKE_SOURCE_DIR}/tests/support)
target_link_libraries(test_controller_arm PRIVATE hdrac_control hdrac_config PkgConfig::CHECK m)
foreach(robot puma560 ur5 panda)
  hdrac_robot_check_suites(test_controller_arm ${robot} arm_realtime arm_laws arm_errors arm_limits)
endforeach()

# controller.position_resolve's rules on scale_to_limits and the re-solve itself (the core's internal
# part_resolve.hpp).
add_executable(test_controller_resolve test_controller_resolve.cpp)
target_include_directories(test_controller_resolve PRIVATE ${CMAKE_SOURCE_DIR}/tests/support
  ${CMAKE_SOURCE_DIR}/controller/core/src)
target_link_libraries(test_controller_resolve PRIVATE hdrac_control hdrac_config PkgConfig::CHECK m)
hdrac_check_suites(test_controller_resolve part_resolve)

add_executable(test_trajectory test_trajectory.cpp ${CMAKE_SOURCE_DIR}/tests/support/alloc_count.c)
target_include_directories(test_trajectory PRIVATE ${CMAKE_SOURCE_DIR}/tests/support)
target_link_libraries(test_trajectory PRIVATE hdrac_controller_node hdrac_runtime PkgConfig::CHECK m)
target_compile_definitions(test_trajectory PRIVATE HDRAC_SOURCE_DIR_FOR_TESTS="${CMAKE_SOURCE_DIR}")
hdrac_check_suites(test_trajectory trajectory trajectory_node)

# The node closed on the ODE plant in one process, each command held several periods (test_closed_loop.cpp).
add_executable(test_closed_loop test_closed_loop.cpp)
target_include_directories(test_closed_loop PRIVATE ${CMAKE_SOURCE_DIR}/tests/support)
target_link_libraries(test_closed_loop PRIVATE hdrac_controller_node hdrac_plant_sim hdrac_runtime PkgConfig::CHECK PkgConfig::ODE m)
target_compile_definitions(test_closed_loop PRIVATE HDRAC_SOURCE_DIR_FOR_TESTS="${CMAKE_SOURCE_DIR}")
hdrac_check_suites(test_closed_loop held_command)
