# tools/hdrac and its Python package (tools/hdrac_tools) run from the source tree with the venv's Python.
# hdrac-replay (C++) lives in replay/, hdrac-logger (C++) in logger/, the export's JSON renderer in jsonrows/.
add_subdirectory(replay)
add_subdirectory(logger)
add_subdirectory(jsonrows)
