# tools/hdrac and its Python package (tools/hdrac_tools) run from the source tree with the venv's Python:
# nothing to compile. hdrac-replay (C++) lives in replay/, hdrac-logger (C++) in logger/.
add_subdirectory(replay)
add_subdirectory(logger)
