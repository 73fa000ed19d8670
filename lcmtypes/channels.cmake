# Writes the C++ header of the channel names from lcmtypes/channels.txt:
#   cmake -DIN=channels.txt -DOUT=channels.hpp -P channels.cmake
# Names: HDRAC_PLANT_STATUS -> kPlantStatus (the family prefix dropped, CamelCase).
file(STRINGS "${IN}" lines)
set(family "")
set(names "")
set(all "")
foreach(line IN LISTS lines)
  string(STRIP "${line}" line)
  if(line STREQUAL "" OR line MATCHES "^#")
    continue()
  endif()
  if(line MATCHES "^family[ \t]+([A-Z0-9_]+)$")
    set(family "${CMAKE_MATCH_1}")
    continue()
  endif()
  if(NOT line MATCHES "^([A-Z0-9_]+)[ \t]+([a-z0-9_]+)$")
    message(FATAL_ERROR "${IN}: cannot read \"${line}\" (want NAME TYPE)")
  endif()
  set(name "${CMAKE_MATCH_1}")
  set(type "${CMAKE_MATCH_2}")
  string(LENGTH "${family}" flen)
  string(SUBSTRING "${name}" 0 ${flen} head)
  if(family STREQUAL "" OR NOT head STREQUAL family)
    message(FATAL_ERROR "${IN}: ${name} does not start with the family \"${family}\"")
  endif()
  string(SUBSTRING "${name}" ${flen} -1 rest)
  string(REPLACE "_" ";" parts "${rest}")
  set(ident "k")
  foreach(p IN LISTS parts)
    string(SUBSTRING "${p}" 0 1 first)
    string(SUBSTRING "${p}" 1 -1 tail)
    string(TOLOWER "${tail}" tail)
    string(APPEND ident "${first}${tail}")
  endforeach()
  string(APPEND names "inline constexpr const char* ${ident} = \"${name}\";  // ${type}\n")
  string(APPEND all "    {\"${name}\", \"${type}\"},\n")
endforeach()
set(text "// Generated from lcmtypes/channels.txt by lcmtypes/channels.cmake: do not edit.
#pragma once

namespace hdrac::channels {

// The channel names, without a --channel-prefix (Bus::channel() and Bus::subscribe() add it).
${names}
// Every name starts with it; loggers record the LCM regex kFamilyRegex.
inline constexpr const char* kFamily = \"${family}\";
inline constexpr const char* kFamilyRegex = \"${family}.*\";

struct Entry {
  const char* name;
  const char* type;  // the lcmtypes/*.lcm type, package hdrac
};
inline constexpr Entry kAll[] = {
${all}};

}  // namespace hdrac::channels
")
file(WRITE "${OUT}" "${text}")
