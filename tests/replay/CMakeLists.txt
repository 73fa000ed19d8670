# Log-replay regression tests: every golden log of tests/data/ (scripts/make-goldens.sh) must replay bit for
# bit; a copy with one altered torque byte must fail, naming the first differing message.
# glibc's libm picks sin, cos, exp, log, atan2... by CPU (FMA/AVX2 variants that differ in the last bit
# now and then): measured, 1-3 of ~150 commands differ between the two in 7-8 of the 9 goldens. The goldens are
# recorded, and replayed here, on the baseline x86-64 variants (the same on every x86-64 CPU), so that they
# replay on any machine; a log recorded and replayed on one machine needs nothing of the kind.
set(HDRAC_PORTABLE_LIBM "GLIBC_TUNABLES=glibc.cpu.hwcaps=-AVX,-AVX2,-FMA,-FMA4")
file(GLOB HDRAC_GOLDEN_LOGS CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/tests/data/*.lcmlog)
foreach(log ${HDRAC_GOLDEN_LOGS})
  get_filename_component(name ${log} NAME_WLE)
  # hdrac-replay's exit status decides (1 on any difference); no PASS_REGULAR_EXPRESSION, which would override
  # it (", N bit-identical" also matched a replay that differed); nothing may be skipped.
  add_test(NAME replay.golden.${name} COMMAND hdrac-replay ${log})
  set_tests_properties(replay.golden.${name} PROPERTIES LABELS replay TIMEOUT 120
    ENVIRONMENT "${HDRAC_PORTABLE_LIBM}" FAIL_REGULAR_EXPRESSION "[(][1-9][0-9]* skipped")
endforeach()

add_test(NAME replay.altered_byte COMMAND ${HDRAC_VENV}/bin/python ${CMAKE_CURRENT_SOURCE_DIR}/test_replay_cli.py)
set_tests_properties(replay.altered_byte PROPERTIES LABELS replay TIMEOUT 300
  ENVIRONMENT "HDRAC_BUILD_DIR=${CMAKE_BINARY_DIR};PYTHONDONTWRITEBYTECODE=1;${HDRAC_PORTABLE_LIBM}"
  FAIL_REGULAR_EXPRESSION "FAIL ")

hdrac_next_port(port)
add_test(NAME replay.live_logplayer COMMAND ${HDRAC_NETNS_RUN} ${HDRAC_VENV}/bin/python
  ${CMAKE_CURRENT_SOURCE_DIR}/test_live_replay.py)
set_tests_properties(replay.live_logplayer PROPERTIES LABELS "replay;e2e" TIMEOUT 300
  ENVIRONMENT "HDRAC_BUILD_DIR=${CMAKE_BINARY_DIR};HDRAC_LCM_URL=udpm://239.255.76.67:${port}?ttl=0;PYTHONDONTWRITEBYTECODE=1;${HDRAC_PORTABLE_LIBM}"
  FAIL_REGULAR_EXPRESSION "FAIL ")
