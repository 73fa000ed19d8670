# hdrac-bench: the benchmarks (issue 8), one JSON document; its peers: Orocos KDL (liborocos-kdl-dev),
# raw LCM, cyclictest (rt-tests). libhdrac_alloc_shim.so: an LD_PRELOAD counting allocator for the daemons.
find_package(orocos_kdl QUIET)
if(NOT orocos_kdl_FOUND)
  pkg_check_modules(OROCOS_KDL IMPORTED_TARGET orocos-kdl)
endif()
if(NOT orocos_kdl_FOUND AND NOT OROCOS_KDL_FOUND)
  message(WARNING "bench: Orocos KDL not found (apt-get install liborocos-kdl-dev); hdrac-bench is not built")
  return()
endif()

add_executable(hdrac-bench main.cpp machine.cpp tick.cpp kdl_peer.cpp alloc_count.c)
target_compile_definitions(hdrac-bench PRIVATE HDRAC_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  HDRAC_BENCH_BUILD_TYPE="${CMAKE_BUILD_TYPE}")
target_link_libraries(hdrac-bench PRIVATE hdrac_control hdrac_config hdrac_runtime)
if(orocos_kdl_FOUND)
  target_include_directories(hdrac-bench PRIVATE ${orocos_kdl_INCLUDE_DIRS})
  target_link_libraries(hdrac-bench PRIVATE ${orocos_kdl_LIBRARIES})
else()
  target_link_libraries(hdrac-bench PRIVATE PkgConfig::OROCOS_KDL)
endif()
