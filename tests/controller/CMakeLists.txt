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
