# libFuzzer harnesses, one per input surface (docs/testing.md, "Fuzzing"). Configured only with HDRAC_FUZZ
# (clang; scripts/fuzz.sh makes build-fuzz/); `ninja hdrac_fuzz` builds them and the libraries they link.
set(HDRAC_FUZZ_HARNESSES udpm decode scenario urdf replay)
find_package(nlohmann_json 3 REQUIRED)

add_custom_target(hdrac_fuzz)
foreach(h ${HDRAC_FUZZ_HARNESSES})
  add_executable(fuzz_${h} EXCLUDE_FROM_ALL fuzz_${h}.cpp)
  target_link_options(fuzz_${h} PRIVATE -fsanitize=fuzzer)
  target_compile_definitions(fuzz_${h} PRIVATE HDRAC_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  add_dependencies(hdrac_fuzz fuzz_${h})
endforeach()
target_link_libraries(fuzz_udpm PRIVATE hdrac_udpm)
target_link_libraries(fuzz_decode PRIVATE hdrac_state_gate hdrac_plant_sim hdrac_runtime)
target_link_libraries(fuzz_scenario PRIVATE hdrac_config nlohmann_json::nlohmann_json)
target_link_libraries(fuzz_urdf PRIVATE hdrac_robot)
target_link_libraries(fuzz_replay PRIVATE hdrac_replay)
