# hdrac-replay: recomputes every logged HDRAC_COMMAND from the logged states and configuration through the
# same ControllerNode the daemon runs; exit 0 only when every command is bit-identical.
add_library(hdrac_replay replay.cpp)
target_include_directories(hdrac_replay PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>)
target_link_libraries(hdrac_replay PUBLIC hdrac_controller_node hdrac_state_gate hdrac_runtime lcm-static)

add_executable(hdrac-replay main.cpp)
target_link_libraries(hdrac-replay PRIVATE hdrac_replay nlohmann_json::nlohmann_json)
install(TARGETS hdrac-replay)
# Symbols bound at start-up, not at their first call inside the timed loop.
target_link_options(hdrac-replay PRIVATE -Wl,-z,now)
