# hdrac_robot: the model library (URDF load, kinematics, Jacobians, Table I, Newton-Euler) and its C API.
# hdrac_robot_c: the same as a shared library, for other languages (the Pinocchio comparison loads it
# through ctypes).
add_library(hdrac_robot
  src/urdf_load.cpp
  src/kinematics.cpp
  src/kinematics7.cpp
  src/dynamics.cpp
  src/dynamics7.cpp
  src/puma_closed_form.cpp
  src/model_c_api.cpp)
target_include_directories(hdrac_robot PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(hdrac_robot PUBLIC Eigen3::Eigen PRIVATE PkgConfig::TINYXML2)
target_compile_definitions(hdrac_robot PUBLIC HDRAC_DEFAULT_URDF="${CMAKE_CURRENT_SOURCE_DIR}/puma560.urdf"
  HDRAC_ROBOT_DIR="${CMAKE_CURRENT_SOURCE_DIR}")

# The C API as a shared library, for other languages (the Python tools load it with ctypes).
add_library(hdrac_robot_c SHARED src/model_c_api.cpp)
target_link_libraries(hdrac_robot_c PRIVATE hdrac_robot)

install(TARGETS hdrac_robot hdrac_robot_c)
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(FILES puma560.urdf ur5.urdf panda.urdf DESTINATION ${CMAKE_INSTALL_DATADIR}/hdrac/robot)
