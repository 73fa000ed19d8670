# hdrac_controller_node: what a live run and its replay share (hold/target capture, the core tick, the
# messages). hdrac_state_gate: the admission of inputs and the watchdog, I/O-free, clock passed in.
# hdrac-controller: the daemon around them.
add_library(hdrac_controller_node controller_node.cpp)
target_include_directories(hdrac_controller_node PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>)
target_link_libraries(hdrac_controller_node PUBLIC hdrac_control hdrac_config hdrac_lcmtypes_cpp)

add_library(hdrac_state_gate state_gate.cpp)
target_include_directories(hdrac_state_gate PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>)
target_link_libraries(hdrac_state_gate PUBLIC hdrac_runtime hdrac_lcmtypes_cpp)

add_executable(hdrac-controller main.cpp)
target_link_libraries(hdrac-controller PRIVATE hdrac_controller_node hdrac_state_gate hdrac_runtime)
install(TARGETS hdrac-controller)
