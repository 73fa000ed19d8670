# tools/hdrac and its Python package (tools/hdrac_tools) run from the source tree with the venv's Python:
# nothing to compile. hdrac-replay (C++) lives in replay/.
add_subdirectory(replay)
