# hdrac_plant_sim: the ODE and MuJoCo worlds built from the robot model, the per-period plant (torque hold, mismatch,
# kick, brake) and command validation. hdrac-plant: the daemon (lockstep and real-time loops over LCM).
# hdrac_plant_c: a plant on either engine through a C API, as a shared library for other languages
# (tools/hdrac agree loads it with ctypes).
add_library(hdrac_plant_sim
  src/world.cpp
  src/mujoco_world.cpp
  src/payload.cpp
  src/plant.cpp
  src/validate.cpp)
target_include_directories(hdrac_plant_sim PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(hdrac_plant_sim PUBLIC hdrac_robot hdrac_runtime hdrac_config PRIVATE PkgConfig::ODE PkgConfig::TINYXML2 hdrac::mujoco)

add_library(hdrac_plant_c SHARED src/plant_c_api.cpp)
target_link_libraries(hdrac_plant_c PRIVATE hdrac_plant_sim)

add_executable(hdrac-plant src/main.cpp)
target_link_libraries(hdrac-plant PRIVATE hdrac_plant_sim hdrac_config hdrac_runtime)
install(TARGETS hdrac-plant hdrac_plant_c)
