# hdrac-logger: records LCM traffic into lcm_eventlog files through a preallocated ring and a writer thread,
# counting seq gaps and repeats on the hdrac channels and every message it drops itself.
add_library(hdrac_logger_core record_ring.cpp channel_stats.cpp)
target_include_directories(hdrac_logger_core PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>)
target_link_libraries(hdrac_logger_core PUBLIC hdrac_lcmtypes_cpp)

add_executable(hdrac-logger main.cpp)
target_link_libraries(hdrac-logger PRIVATE hdrac_logger_core hdrac_runtime lcm-static Threads::Threads
  nlohmann_json::nlohmann_json)
install(TARGETS hdrac-logger)
