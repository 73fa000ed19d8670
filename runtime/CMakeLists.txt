# hdrac_udpm: LCM's UDP multicast wire format, read and reassembled, and sent as LCM 1.5 sends it, on the
# caller's thread (udpm_wire.hpp, udpm_receiver.hpp, udpm_sender.hpp). hdrac_udpm_c: its parser and reassembler through a C API (udpm_c.h), as the shared
# library libhdrac_udpm_c.so, which the Python tools load (tools/hdrac_tools/busrecv.py).
add_library(hdrac_udpm src/udpm_receiver.cpp src/udpm_sender.cpp)
target_include_directories(hdrac_udpm PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)

add_library(hdrac_udpm_c SHARED src/udpm_c_api.cpp)
target_include_directories(hdrac_udpm_c PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(hdrac_udpm_c PRIVATE hdrac_udpm)
# only the C API is exported: the C++ of its static libraries stays inside
set_target_properties(hdrac_udpm_c PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
target_link_options(hdrac_udpm_c PRIVATE -Wl,--exclude-libs,ALL)

# hdrac_runtime: the daemon runtime both daemons link (the transports, LCM bus and receive queues, safe
# decoding, fixed-rate loop, real-time setup, SIGINT/SIGTERM handling, the common command line), namespace
# hdrac::common.
# Headers: include/hdrac/runtime/.
add_library(hdrac_runtime
  src/bus.cpp
  src/transport.cpp
  src/udpm_transport.cpp
  src/lcm_transport.cpp
  src/memory_transport.cpp
  src/receive_filter.cpp
  src/joint_codec.cpp
  src/rate_loop.cpp
  src/realtime.cpp
  src/shutdown.cpp
  src/cli.cpp)
target_include_directories(hdrac_runtime PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(hdrac_runtime PUBLIC hdrac_udpm lcm-static hdrac_lcmtypes_cpp)
