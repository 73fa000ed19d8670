add_executable(test_control test_control.cpp alloc_count.c)
target_link_libraries(test_control PRIVATE hdrac_control PkgConfig::CHECK m)
hdrac_check_suites(test_control damping laws degenerate examples realtime errors)

add_executable(test_control_c test_control_c.c)
target_link_libraries(test_control_c PRIVATE hdrac_control PkgConfig::CHECK m)
set_target_properties(test_control_c PROPERTIES LINKER_LANGUAGE CXX)
hdrac_check_suites(test_control_c c_api)
