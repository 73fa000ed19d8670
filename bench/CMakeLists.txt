# hdrac-bench: the benchmarks, one JSON document; its peers: Orocos KDL (liborocos-kdl-dev),
# raw LCM, cyclictest (rt-tests). libhdrac_alloc_shim.so: an LD_PRELOAD counting allocator for the daemons.
# (KDL is a bootstrap package: without it the configure fails rather than leave bench.quick out.)
find_package(orocos_kdl QUIET)
if(NOT orocos_kdl_FOUND)
  pkg_check_modules(OROCOS_KDL REQUIRED IMPORTED_TARGET orocos-kdl)
endif()

add_library(hdrac_alloc_shim SHARED alloc_shim.c)
target_include_directories(hdrac_alloc_shim PRIVATE ${CMAKE_SOURCE_DIR}/tests/support)
set_target_properties(hdrac_alloc_shim PROPERTIES C_VISIBILITY_PRESET default)

add_executable(hdrac-bench main.cpp machine.cpp tick.cpp kdl_peer.cpp roundtrip.cpp lockstep.cpp jitter.cpp scaling.cpp lcm_util.cpp proc.cpp
  ${CMAKE_SOURCE_DIR}/tests/support/alloc_count.c)
target_include_directories(hdrac-bench PRIVATE ${CMAKE_SOURCE_DIR}/tests/support)
add_dependencies(hdrac-bench hdrac_alloc_shim hdrac-controller hdrac-replay hdrac-plant hdrac-logger)
target_compile_definitions(hdrac-bench PRIVATE HDRAC_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  HDRAC_BENCH_BUILD_TYPE="${CMAKE_BUILD_TYPE}")
target_link_libraries(hdrac-bench PRIVATE hdrac_controller_node hdrac_state_gate hdrac_plant_sim hdrac_control hdrac_config hdrac_runtime
  nlohmann_json::nlohmann_json)
if(orocos_kdl_FOUND)
  target_include_directories(hdrac-bench PRIVATE ${orocos_kdl_INCLUDE_DIRS})
  target_link_libraries(hdrac-bench PRIVATE ${orocos_kdl_LIBRARIES})
else()
  target_link_libraries(hdrac-bench PRIVATE PkgConfig::OROCOS_KDL)
endif()

# ctest bench.quick (label bench): the report of --quick is well-formed, has every section, and every
# control loop's allocation count is 0. Timings are not asserted.
# The top level calls enable_testing() after adding the parts, so call it here too (idempotent).
if(BUILD_TESTING)
  enable_testing()
  find_package(Python3 COMPONENTS Interpreter REQUIRED)
  add_test(NAME bench.quick COMMAND ${Python3_EXECUTABLE} ${CMAKE_SOURCE_DIR}/tests/bench/check_bench.py
    $<TARGET_FILE:hdrac-bench>)
  set_tests_properties(bench.quick PROPERTIES LABELS bench TIMEOUT 300 RUN_SERIAL TRUE)
endif()
