add_executable(test_config test_config.cpp)
target_link_libraries(test_config PRIVATE hdrac_config PkgConfig::CHECK nlohmann_json::nlohmann_json)
hdrac_check_suites(test_config scenarios errors json schema)
