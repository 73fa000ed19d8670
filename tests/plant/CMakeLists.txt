# Plant tests: Check suites of the ODE world and the plant (label unit), and end-to-end runs of
# hdrac-plant against a gravity-compensation test controller over real LCM in a private network namespace,
# one port per test (label e2e).
add_executable(test_plant_sim test_plant_sim.cpp)
target_link_libraries(test_plant_sim PRIVATE hdrac_plant_sim hdrac_config PkgConfig::CHECK)
hdrac_check_suites(test_plant_sim angles accuracy drift trajectory step_time initial features validate)
