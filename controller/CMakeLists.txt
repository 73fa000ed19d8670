# hdrac_control: the controller core (laws, damping factors, task errors, computed torque), its C API and
# the ideal computed-torque simulator. The daemon lives in daemon/ and links this library.
add_library(hdrac_control
  core/src/damping.cpp
  core/src/orientation.cpp
  core/src/dddlsm.cpp
  core/src/law.cpp
  core/src/arm_law.cpp
  core/src/singular.cpp
  core/src/limits.cpp
  core/src/part_resolve.cpp
  core/src/controller.cpp
  core/src/controller_c_api.cpp
  core/src/simulate.cpp)
target_include_directories(hdrac_control PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/core/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}/config/include>)
target_link_libraries(hdrac_control PUBLIC hdrac_robot Eigen3::Eigen hdrac_motion)

# hdrac_motion: the trajectories (trajectory.hpp). Apart because Ruckig's headers need C++20, which its
# target would otherwise impose on the whole core; its header keeps Ruckig behind a pointer.
add_library(hdrac_motion core/src/trajectory.cpp)
target_include_directories(hdrac_motion PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/core/include> $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}/config/include>)
target_link_libraries(hdrac_motion PUBLIC Eigen3::Eigen PRIVATE ruckig::ruckig)
set_target_properties(hdrac_motion PROPERTIES POSITION_INDEPENDENT_CODE ON)

install(TARGETS hdrac_control hdrac_motion)
install(DIRECTORY core/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})

add_subdirectory(daemon)
