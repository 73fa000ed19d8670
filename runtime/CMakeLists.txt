# hdrac_runtime: the daemon runtime both daemons link (LCM bus and receive queues, safe decoding, fixed-rate
# loop, real-time setup, SIGINT/SIGTERM handling, the common command line), namespace hdrac::common.
# Headers: include/hdrac/runtime/.
add_library(hdrac_runtime
  src/bus.cpp
  src/udpm_receiver.cpp
  src/joint_codec.cpp
  src/rate_loop.cpp
  src/realtime.cpp
  src/shutdown.cpp
  src/cli.cpp)
target_include_directories(hdrac_runtime PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(hdrac_runtime PUBLIC lcm-static hdrac_lcmtypes_cpp)
