# tools/hdrac and its Python package (tools/hdrac_tools) run from the source tree with the venv's Python:
# nothing to compile. hdrac-replay (C++) lives in replay/, hdrac-logger (C++) in logger/.
foreach(sub replay logger)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${sub}/CMakeLists.txt)
    add_subdirectory(${sub})
  endif()
endforeach()
