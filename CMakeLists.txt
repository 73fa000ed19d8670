cmake_minimum_required(VERSION 3.16)
project(hdrac VERSION 0.1.0 LANGUAGES C CXX)

# Build with scripts/bootstrap.sh (make build/test/demo): it points CMAKE_PREFIX_PATH at the venv's
# site-packages, where the lcm wheel keeps its CMake config.
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_C_STANDARD 11)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()
add_compile_options(-Wall -Wextra)
# The sanitizer sweep: AddressSanitizer (with LeakSanitizer) and UndefinedBehaviorSanitizer in every target;
# use with CMAKE_BUILD_TYPE=Debug in a build tree of its own. hdrac-bench's LD_PRELOAD shim cannot run
# under ASan (label bench); the real-time tests are too slow under it to meet their bounds.
option(HDRAC_SANITIZE "Build with -fsanitize=address,undefined" OFF)
if(HDRAC_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
# The fuzzing build (scripts/fuzz.sh, a tree of its own: build-fuzz/): clang with libFuzzer's coverage
# instrumentation, AddressSanitizer and UndefinedBehaviorSanitizer in every library; the harnesses of
# tests/fuzz/ link libFuzzer's main. Only the harnesses (target hdrac_fuzz) and what they link are built there.
option(HDRAC_FUZZ "Build the libFuzzer harnesses of tests/fuzz (clang only)" OFF)
if(HDRAC_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "HDRAC_FUZZ needs clang (CC=clang-14 CXX=clang++-14); scripts/fuzz.sh configures it")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
    -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
include(GNUInstallDirs)

option(BUILD_TESTING "Build the Check suites and end-to-end tests" ON)
set(HDRAC_VENV "${CMAKE_SOURCE_DIR}/.venv" CACHE PATH "The project's Python venv (holds the lcm wheel)")

# --- dependencies -----------------------------------------------------------------------------------------
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(PkgConfig REQUIRED)
pkg_check_modules(ODE REQUIRED IMPORTED_TARGET ode)
pkg_check_modules(TINYXML2 REQUIRED IMPORTED_TARGET tinyxml2)
find_package(yaml-cpp REQUIRED)
# Ruckig, the jerk-limited set-point generator of the `waypoints` trajectory: scripts/bootstrap.sh builds the
# pinned source release into .deps/ (its PyPI wheel's static library does not link with Debian 12's GCC)
find_package(ruckig 0.19.4 EXACT REQUIRED CONFIG HINTS ${CMAKE_SOURCE_DIR}/.deps/ruckig-0.19.4)
find_package(Threads REQUIRED)
find_package(nlohmann_json 3.11 REQUIRED)  # every JSON C++ writes or reads

# MuJoCo, the plant's second engine: the mujoco-core wheel in the venv ships libmujoco.so.4.2.0 and its C
# headers but no CMake config, so the venv's python says where they are.
set(HDRAC_MUJOCO_VERSION 4.2.0)
execute_process(COMMAND "${HDRAC_VENV}/bin/python" -c "import mujoco, os; print(mujoco.__version__); print(os.path.dirname(mujoco.__file__))"
  OUTPUT_VARIABLE _hdrac_mj RESULT_VARIABLE _hdrac_mj_rc ERROR_QUIET OUTPUT_STRIP_TRAILING_WHITESPACE)
string(REPLACE "\n" ";" _hdrac_mj "${_hdrac_mj}")
list(LENGTH _hdrac_mj _hdrac_mj_n)
if(NOT _hdrac_mj_rc EQUAL 0 OR NOT _hdrac_mj_n EQUAL 2)
  message(FATAL_ERROR "MuJoCo ${HDRAC_MUJOCO_VERSION} is not in the venv ${HDRAC_VENV}: run scripts/bootstrap.sh, "
    "or ${HDRAC_VENV}/bin/python -m pip install mujoco==${HDRAC_MUJOCO_VERSION}")
endif()
list(GET _hdrac_mj 0 _hdrac_mj_version)
list(GET _hdrac_mj 1 HDRAC_MUJOCO_DIR)
if(NOT _hdrac_mj_version STREQUAL HDRAC_MUJOCO_VERSION OR NOT EXISTS "${HDRAC_MUJOCO_DIR}/libmujoco.so.${HDRAC_MUJOCO_VERSION}"
   OR NOT EXISTS "${HDRAC_MUJOCO_DIR}/include/mujoco/mujoco.h")
  message(FATAL_ERROR "the venv's mujoco is ${_hdrac_mj_version} at ${HDRAC_MUJOCO_DIR}, without "
    "libmujoco.so.${HDRAC_MUJOCO_VERSION} or include/mujoco/mujoco.h: "
    "${HDRAC_VENV}/bin/python -m pip install mujoco==${HDRAC_MUJOCO_VERSION}")
endif()
add_library(hdrac::mujoco INTERFACE IMPORTED)
set_target_properties(hdrac::mujoco PROPERTIES
  INTERFACE_INCLUDE_DIRECTORIES "${HDRAC_MUJOCO_DIR}/include"
  INTERFACE_LINK_LIBRARIES "-L${HDRAC_MUJOCO_DIR};-l:libmujoco.so.${HDRAC_MUJOCO_VERSION};-Wl,-rpath,${HDRAC_MUJOCO_DIR}")
message(STATUS "MuJoCo ${_hdrac_mj_version}: ${HDRAC_MUJOCO_DIR}")

# The lcm wheel's lcmTargets.cmake names GLib2::glib without defining it.
if(NOT TARGET GLib2::glib)
  find_library(HDRAC_GLIB_LIBRARY NAMES glib-2.0 libglib-2.0.so.0 REQUIRED)
  add_library(GLib2::glib INTERFACE IMPORTED)
  set_target_properties(GLib2::glib PROPERTIES INTERFACE_LINK_LIBRARIES "${HDRAC_GLIB_LIBRARY}")
endif()
find_package(lcm 1.5 CONFIG REQUIRED)
include(${LCM_USE_FILE})
get_filename_component(HDRAC_LCM_SITE "${lcm_DIR}/../../.." ABSOLUTE)  # the venv's site-packages
set(HDRAC_LCM_LOGGER "${HDRAC_LCM_SITE}/bin/lcm-logger")
set(HDRAC_LCM_JAR "${HDRAC_LCM_SITE}/share/java/lcm.jar")

# --- the parts ------------------------------------------------------------------------------------------------------
# Every part and every test area is in every build: a missing one is a configure error, never a
# quietly smaller build or suite.
if(HDRAC_SKIP_ROOMS OR HDRAC_SKIP_TESTS)
  message(FATAL_ERROR "HDRAC_SKIP_ROOMS/HDRAC_SKIP_TESTS are gone: every part and test area is built; "
    "configure without them (cmake -U 'HDRAC_SKIP_*')")
endif()
unset(HDRAC_SKIP_ROOMS CACHE)
unset(HDRAC_SKIP_TESTS CACHE)
add_subdirectory(lcmtypes)
add_subdirectory(robot)
add_subdirectory(runtime)
add_subdirectory(config)
add_subdirectory(controller)
add_subdirectory(plant)
add_subdirectory(tools)
add_subdirectory(bench)

if(HDRAC_FUZZ)
  add_subdirectory(tests/fuzz)
endif()

if(BUILD_TESTING)
  enable_testing()
  pkg_check_modules(CHECK REQUIRED IMPORTED_TARGET check)
  add_subdirectory(tests)
endif()
