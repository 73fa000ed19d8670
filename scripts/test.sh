#!/usr/bin/env bash
# Runs the whole ctest suite: first everything that does not time real daemons over LCM, two at a time;
# then the end-to-end, fault and benchmark tests one at a time, because on a 2-core machine a real-time
# run or a lockstep pair at full speed beside another such test starves the other one's lcm-logger and
# loops of CPU. Tests that use LCM put themselves into a private network namespace (tests/netns-run).
# The serial phase judges real-time behaviour by wall-clock bounds on a machine without PREEMPT_RT, where a
# stall of tens of ms now and then is normal (the soak saw 66 ms): a test that fails there is run again, up
# to twice, and ctest's output says which ones needed it. A test that fails three times fails the suite.
# (The parallel phase, whose launcher and bus tests also run real LCM beside each other, gets one retry.)
# Extra arguments go to both ctest runs (e.g. -R NAME).
set -uo pipefail
cd "$(dirname "$0")/.."
start=$(date +%s)
scripts/bootstrap.sh --test-venv || exit 1
serial='e2e|faults|bench'
ctest --test-dir build --output-on-failure -j2 --timeout 600 --repeat until-pass:2 -LE "soak|$serial" "$@"
parallel_rc=$?
ctest --test-dir build --output-on-failure --timeout 900 --repeat until-pass:3 -L "$serial" -LE soak "$@"
serial_rc=$?
echo "[test] suite took $(( $(date +%s) - start )) s"
[[ $parallel_rc -eq 0 && $serial_rc -eq 0 ]]
