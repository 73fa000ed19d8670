# Fault injection: hostile input, killed and stalled daemons, a lossy link between two network namespaces,
# isolation by channel prefix, the logger under stalls. Label `faults`; the soak (scripts/soak.sh) has label
# `soak`. The daemons and loggers are started and stopped through tools/hdrac_tools/harness.py (faultlib).
# Each test runs inside tests/netns-run with its own LCM port; the ones that need the CPU to themselves
# (real time, kill timing, netem) are RUN_SERIAL; the real-time ones (REALTIME, label realtime) run under
# tests/rt-evidence. Lockstep ones never do: they are deterministic, and their counts are exact.
set(HDRAC_FAULTS_PY ${HDRAC_VENV}/bin/python)
set(HDRAC_FAULTS_DIR ${CMAKE_CURRENT_SOURCE_DIR})

# hdrac_fault_test(NAME SCRIPT [SERIAL] [REALTIME] [TIMEOUT s] ARGS...)
function(hdrac_fault_test name script)
  cmake_parse_arguments(F "SERIAL;REALTIME" "TIMEOUT" "ARGS" ${ARGN})
  hdrac_next_port(port)
  if(NOT F_TIMEOUT)
    set(F_TIMEOUT 120)
  endif()
  set(labels faults)
  set(rt "")
  if(F_REALTIME)
    hdrac_rt_evidence(rt faults.${name})
    set(labels "faults;realtime")
  endif()
  add_test(NAME faults.${name}
    COMMAND ${rt} ${HDRAC_NETNS_RUN} ${HDRAC_FAULTS_PY} ${HDRAC_FAULTS_DIR}/${script} --port ${port} ${F_ARGS})
  set_tests_properties(faults.${name} PROPERTIES LABELS "${labels}" TIMEOUT ${F_TIMEOUT}
    ENVIRONMENT "HDRAC_BUILD_DIR=${CMAKE_BINARY_DIR};HDRAC_SOURCE_DIR=${CMAKE_SOURCE_DIR};HDRAC_PORT=${port}")
  if(F_SERIAL)
    set_tests_properties(faults.${name} PROPERTIES RUN_SERIAL TRUE)
  endif()
endfunction()

# Serial: a lockstep pair runs at 600 periods per wall second beside the injector, which takes a core.
# hdrac-logger must keep every message (no loss tolerated; lcm-logger, with its LCM queue of 30, lost up to
# 0.4 % here).
foreach(mode lockstep realtime)
  foreach(target controller plant)
    if(mode STREQUAL lockstep)
      hdrac_fault_test(hostile.${mode}.${target} hostile.py SERIAL ARGS --mode ${mode} --target ${target} --lockstep-rate 600)
    else()
      hdrac_fault_test(hostile.${mode}.${target} hostile.py SERIAL REALTIME ARGS --mode ${mode} --target ${target})
    endif()
  endforeach()
endforeach()

# Killed and stalled daemons, the launcher naming the dead child.
hdrac_fault_test(kill.plant.realtime kill.py SERIAL REALTIME ARGS --case plant --mode realtime)
hdrac_fault_test(kill.plant.lockstep kill.py ARGS --case plant --mode lockstep)
hdrac_fault_test(kill.controller.realtime kill.py SERIAL REALTIME ARGS --case controller --mode realtime)
hdrac_fault_test(kill.controller.lockstep kill.py ARGS --case controller --mode lockstep)
hdrac_fault_test(kill.stop.realtime kill.py SERIAL REALTIME ARGS --case stop --mode realtime)
hdrac_fault_test(kill.launcher.realtime kill.py SERIAL REALTIME ARGS --case launcher --mode realtime)

# Two hosts: plant and controller in two network namespaces made by the test (veth, multicast route,
# ttl=1), 10 % loss and 1 ms delay each way (netem, or relay.py where the kernel has no netem).
hdrac_fault_test(twohosts.realtime twohosts.py SERIAL REALTIME ARGS --mode realtime)
hdrac_fault_test(twohosts.lockstep twohosts.py SERIAL ARGS --mode lockstep)
# without real root (tests/netns-run falls back to a user namespace) ip netns add is refused: skipped, said so
set_tests_properties(faults.twohosts.realtime faults.twohosts.lockstep PROPERTIES SKIP_RETURN_CODE 77)

# Isolation: two pairs on one URL, different --channel-prefix.
hdrac_fault_test(isolation isolation.py)

# The logger under stalls (logger_stall.py): 1 kHz real time, hdrac-logger and lcm-logger recording at once
# while every core stalls 20 ms a second; 60 s here, 10 minutes in the soak (make soak; label soak, so
# make test leaves it out). Skipped (77) where SCHED_FIFO is not permitted.
hdrac_fault_test(logger_stall logger_stall.py SERIAL TIMEOUT 300 ARGS --seconds 60)
set_tests_properties(faults.logger_stall PROPERTIES SKIP_RETURN_CODE 77)
hdrac_next_port(soak_port)
add_test(NAME faults.soak COMMAND ${CMAKE_SOURCE_DIR}/scripts/soak.sh)
set_tests_properties(faults.soak PROPERTIES LABELS soak TIMEOUT 1200 RUN_SERIAL TRUE SKIP_RETURN_CODE 77
  ENVIRONMENT "HDRAC_BUILD_DIR=${CMAKE_BINARY_DIR};SOAK_PORT=${soak_port};SOAK_OUT=${CMAKE_BINARY_DIR}/soak")

# Garbage LCM fragment headers (LC03): the daemons survive and recover (the loss during it is a figure).
hdrac_fault_test(lc03.realtime lc03.py SERIAL REALTIME)

# Random datagrams on the bus during a real-time launch, as fast as one sender goes: every process exits 0,
# the plant completes the run, the log replays bit for bit.
hdrac_fault_test(blast.realtime blast.py SERIAL REALTIME ARGS --seconds 10)
