# libhdrac_jsonrows: the JSON text of many like-shaped LCM messages at once, as MCAP records, for
# tools/hdrac export (hdrac_tools/jsonrows.py loads it from <build>/lib; without it the export is pure
# Python, the same bytes, slower).
add_library(hdrac_jsonrows MODULE jsonrows.cpp)
set_target_properties(hdrac_jsonrows PROPERTIES CXX_VISIBILITY_PRESET default)
target_compile_options(hdrac_jsonrows PRIVATE -O2)
