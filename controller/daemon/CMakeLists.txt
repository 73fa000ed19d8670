# hdrac_controller_node: what a live run and its replay share (validation, hold/target capture, the core
# tick, the messages). hdrac-controller: the daemon around it.
add_library(hdrac_controller_node controller_node.cpp)
target_include_directories(hdrac_controller_node PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>)
target_link_libraries(hdrac_controller_node PUBLIC hdrac_control hdrac_config hdrac_lcmtypes_cpp)

add_executable(hdrac-controller main.cpp)
target_link_libraries(hdrac-controller PRIVATE hdrac_controller_node hdrac_runtime)
install(TARGETS hdrac-controller)
