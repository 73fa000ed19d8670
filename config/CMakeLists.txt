# hdrac_config: the configuration structs (config.hpp) and the table of their keys (config_schema.hpp),
# scenario YAML in with --set overrides, the effective configuration as JSON out (config_io.hpp), and the
# start joints of a scenario (initial_state.hpp), namespace hdrac. Headers: include/hdrac/config/.
add_library(hdrac_config src/config_schema.cpp src/config_yaml.cpp src/initial_state.cpp)
target_include_directories(hdrac_config PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(hdrac_config PUBLIC Eigen3::Eigen hdrac_robot PRIVATE yaml-cpp nlohmann_json::nlohmann_json)
target_compile_definitions(hdrac_config PRIVATE HDRAC_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
