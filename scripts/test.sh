#!/usr/bin/env bash
# Runs the whole ctest suite: first everything that does not time real daemons over LCM, two at a time;
# then the end-to-end, fault, benchmark and other real-time tests one at a time, because on a 2-core
# machine a real-time run or a lockstep pair at full speed beside another such test starves the other
# one's lcm-logger and loops of CPU. Tests that use LCM put themselves into a private network namespace
# (tests/netns-run).
# Nothing runs twice. The real-time tests (label realtime) run under tests/rt-evidence, beside a record of
# the machine's own stalls: a timing bound holds when the value is within the bound plus the time the
# machine stalled in the bound's window (docs/testing.md). The bounds that held only so are listed at the
# end with their figures; every other failure fails the suite. Then the fuzz harnesses, 20 s each
# (scripts/fuzz.sh).
# Extra arguments go to both ctest runs (e.g. -R NAME).
set -uo pipefail
cd "$(dirname "$0")/.."
start=$(date +%s)
scripts/bootstrap.sh --test-venv || exit 1
scripts/bootstrap.sh --sweep-venv || exit 1  # example-robot-data's URDFs, for e2e.joint_limits
report=build/rt-evidence.jsonl  # tests/CMakeLists.txt: HDRAC_RT_EVIDENCE_REPORT
: >"$report"
serial='e2e|faults|bench|realtime'
ctest --test-dir build --output-on-failure -j2 --timeout 600 -LE "soak|$serial" "$@"
parallel_rc=$?
ctest --test-dir build --output-on-failure --timeout 1200 -L "$serial" -LE soak "$@"
serial_rc=$?
# The libFuzzer harnesses (tests/fuzz/): every corpus and regression input once, then 20 s of fuzzing each;
# without clang-14 this step fails, it is never skipped.
FUZZ_SECONDS=20 scripts/fuzz.sh
fuzz_rc=$?
python3 - "$report" <<'EOF'
import json, sys
records = [json.loads(l) for l in open(sys.argv[1]) if l.strip()]
held = [r for r in records if "held" in r]
inner = [r for r in records if "inner_rerun" in r]
print(f"[test] tests whose timing bounds held only with the machine's stalls added: {len(held)}" + ("" if held else " (none)"))
for r in held:
    print(f"[test]   {r['test']}")
    for e in r["held"]:
        print(f"[test]     {e}")
for r in inner:
    print(f"[test] {r['test']} ran a part of itself again: {r['inner_rerun']}")
EOF
echo "[test] suite took $(( $(date +%s) - start )) s"
[[ $parallel_rc -eq 0 && $serial_rc -eq 0 && $fuzz_rc -eq 0 ]]
