# The Python log tools and the launcher (tools/hdrac), tested with synthetic logs and fake daemons, with the
# venv's Python. They need the generated Python types (and the jar, for spy), the export's renderer, the
# robot model's C API (for view) and the udpm receiver's (busrecv, for every tool that listens on the bus):
# the fixture builds them.
set(HDRAC_TOOLS_PY ${HDRAC_VENV}/bin/python)

add_test(NAME tools.lcmtypes
  COMMAND ${CMAKE_COMMAND} --build ${CMAKE_BINARY_DIR} --target hdrac_lcmtypes_py hdrac_lcmtypes_jar hdrac_jsonrows
  hdrac_robot_c hdrac_udpm_c hdrac_plant_c)
set_tests_properties(tools.lcmtypes PROPERTIES FIXTURES_SETUP hdrac_tools_types LABELS tools TIMEOUT 300)

# hdrac_tools_test(NAME SCRIPT [NETNS] [REALTIME]): ctest entry tools.NAME; NETNS runs it in a private network
# namespace with a port of its own; REALTIME beside a record of the machine's stalls (rt-evidence, label
# realtime; its unittest checks carry no bounds, so the stalls change no result).
function(hdrac_tools_test name script)
  set(out ${CMAKE_CURRENT_BINARY_DIR}/${name})
  set(env "HDRAC_BUILD_DIR=${CMAKE_BINARY_DIR};HDRAC_TEST_OUT=${out};MPLBACKEND=Agg")
  set(rt "")
  if("REALTIME" IN_LIST ARGN)
    hdrac_rt_evidence(rt tools.${name})
  endif()
  if("NETNS" IN_LIST ARGN)
    hdrac_next_port(port)
    add_test(NAME tools.${name}
      COMMAND ${rt} ${HDRAC_NETNS_RUN} ${HDRAC_TOOLS_PY} ${CMAKE_CURRENT_SOURCE_DIR}/${script})
    list(APPEND env "HDRAC_TEST_PORT=${port}")
  else()
    add_test(NAME tools.${name} COMMAND ${HDRAC_TOOLS_PY} ${CMAKE_CURRENT_SOURCE_DIR}/${script})
  endif()
  file(MAKE_DIRECTORY ${out})
  set_tests_properties(tools.${name} PROPERTIES ENVIRONMENT "${env}" FIXTURES_REQUIRED hdrac_tools_types
    LABELS tools TIMEOUT 300)
endfunction()

hdrac_tools_test(cli test_cli.py)
hdrac_tools_test(schema test_schema.py)
hdrac_tools_test(channels test_channels.py)
hdrac_tools_test(metrics test_metrics.py)
hdrac_tools_test(metrics_memory test_metrics_memory.py)
hdrac_tools_test(metrics_settle test_metrics_settle.py)
hdrac_tools_test(logread test_logread.py)
hdrac_tools_test(plot test_plot.py)
hdrac_tools_test(export test_export.py)
hdrac_tools_test(unreadable test_unreadable.py)
hdrac_tools_test(sweep_oracle test_sweep_oracle.py)
hdrac_tools_test(launch test_launch.py NETNS)
hdrac_tools_test(spy test_spy.py NETNS)
hdrac_tools_test(busrecv test_busrecv.py NETNS)
hdrac_tools_test(udpm_sender test_udpm_sender.py NETNS)
hdrac_tools_test(bus_garbage test_bus_garbage.py NETNS)
hdrac_tools_test(launch_daemons test_launch_daemons.py NETNS)
# real daemons, one run in real time with lcm-logger: with the end-to-end tests, one at a time (label e2e)
set_property(TEST tools.launch_daemons APPEND PROPERTY LABELS e2e)
hdrac_tools_test(view test_view.py NETNS)
hdrac_tools_test(viewlive_frames test_viewlive_frames.py)
hdrac_tools_test(view_live test_view_live.py NETNS REALTIME)
# Real daemons and a browser on 2 cores: run them in the serial phase, with the end-to-end tests.
set_tests_properties(tools.view tools.view_live PROPERTIES LABELS "tools;e2e" RUN_SERIAL TRUE TIMEOUT 600)
set_property(TEST tools.view_live APPEND PROPERTY LABELS realtime)

# hdrac-logger: its ring and seq accounting (Check), and the program over real LCM (netns).
add_executable(test_logger_core test_logger_core.cpp)
target_link_libraries(test_logger_core PRIVATE hdrac_logger_core PkgConfig::CHECK Threads::Threads)
hdrac_check_suites(test_logger_core logger_core)
hdrac_tools_test(logger test_logger.py NETNS)
# the engines against Pinocchio: needs the test venv (.venv-test) and the plant's and the model's C APIs
hdrac_tools_test(agree test_agree.py)
# the same on the Panda, from two lockstep runs of the real daemons it makes itself: one at a time (label e2e)
hdrac_tools_test(agree_panda test_agree_panda.py NETNS)
set_property(TEST tools.agree_panda APPEND PROPERTY LABELS e2e)
# with a payload: two lockstep runs of the daemons (label e2e)
hdrac_tools_test(agree_payload test_agree_payload.py NETNS)
set_property(TEST tools.agree_payload APPEND PROPERTY LABELS e2e)
