# Bindings for C, C++, Python and Java, generated at build time by the wheel's lcm-gen.
file(GLOB HDRAC_LCM_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.lcm)

lcm_wrap_types(
  C_SOURCES c_sources C_HEADERS c_headers
  CPP_HEADERS cpp_headers
  PYTHON_SOURCES python_sources
  JAVA_SOURCES java_sources
  DESTINATION ${CMAKE_BINARY_DIR}/lcmtypes
  ${HDRAC_LCM_FILES})

lcm_add_library(hdrac_lcmtypes_c C STATIC ${c_sources} ${c_headers})
target_include_directories(hdrac_lcmtypes_c INTERFACE $<BUILD_INTERFACE:${CMAKE_BINARY_DIR}/lcmtypes>)

# The channel names (lcmtypes/channels.txt) as constexpr strings, <hdrac/channels.hpp>.
set(HDRAC_CHANNELS_HPP ${CMAKE_BINARY_DIR}/lcmtypes/hdrac/channels.hpp)
add_custom_command(OUTPUT ${HDRAC_CHANNELS_HPP}
  COMMAND ${CMAKE_COMMAND} -DIN=${CMAKE_CURRENT_SOURCE_DIR}/channels.txt -DOUT=${HDRAC_CHANNELS_HPP}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/channels.cmake
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/channels.txt ${CMAKE_CURRENT_SOURCE_DIR}/channels.cmake
  COMMENT "Generating hdrac/channels.hpp")

lcm_add_library(hdrac_lcmtypes_cpp CPP ${cpp_headers} ${HDRAC_CHANNELS_HPP})
target_include_directories(hdrac_lcmtypes_cpp INTERFACE $<BUILD_INTERFACE:${CMAKE_BINARY_DIR}/lcmtypes>)

# Earlier layouts of a message (legacy/), for the Python log tools only: they read older logs with them.
file(GLOB HDRAC_LEGACY_LCM_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/legacy/*.lcm)
lcm_wrap_types(PYTHON_SOURCES legacy_python_sources DESTINATION ${CMAKE_BINARY_DIR}/lcmtypes ${HDRAC_LEGACY_LCM_FILES})

add_custom_target(hdrac_lcmtypes_py ALL DEPENDS ${python_sources} ${legacy_python_sources})

find_package(Java 11 COMPONENTS Development REQUIRED)
include(UseJava)
add_jar(hdrac_lcmtypes_jar SOURCES ${java_sources} INCLUDE_JARS ${HDRAC_LCM_JAR}
  OUTPUT_NAME hdrac-lcmtypes OUTPUT_DIR ${CMAKE_BINARY_DIR}/share/java)

install(FILES ${HDRAC_LCM_FILES} DESTINATION ${CMAKE_INSTALL_DATADIR}/hdrac/lcmtypes)
install(DIRECTORY ${CMAKE_BINARY_DIR}/lcmtypes/hdrac DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
  FILES_MATCHING PATTERN "*.h" PATTERN "*.hpp")
install_jar(hdrac_lcmtypes_jar DESTINATION ${CMAKE_INSTALL_DATADIR}/java)
