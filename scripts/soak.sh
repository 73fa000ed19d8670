#!/usr/bin/env bash
# make soak: log integrity over a long real-time run under stalls. Plant and controller at 1 kHz
# (scenarios/example2.yaml with controller.period=0.001), real time, for SOAK_SECONDS (default 600), recorded
# at once by hdrac-logger and lcm-logger while every core stalls 20 ms each second (a SCHED_FIFO 50 spinner
# pinned to each, above the loggers and below the daemons, and a busy loop at normal priority), inside a
# private network namespace (tests/netns-run). tests/faults/logger_stall.py then asserts that hdrac-logger's
# log holds every state the plant published (seq 0..N-1, no gap, no repeat), one HDRAC_PLANT_STATUS per
# state, every command the controller reports sending, and that hdrac-logger dropped nothing; it prints
# what each logger lost in that one run. Exits non-zero on any failure (77: SCHED_FIFO not permitted).
#   SOAK_SECONDS=60 scripts/soak.sh         # the version make test runs (faults.logger_stall)
#   HDRAC_BUILD_DIR=/tmp/b scripts/soak.sh  # another build tree
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build="${HDRAC_BUILD_DIR:-$root/build}"
seconds="${SOAK_SECONDS:-600}"
port="${SOAK_PORT:-17690}"
out="${SOAK_OUT:-$root/out/soak}"
py="$root/.venv/bin/python"
export HDRAC_BUILD_DIR="$build" HDRAC_SOURCE_DIR="$root" HDRAC_PORT="$port"
mkdir -p "$out"
for b in hdrac-plant hdrac-controller hdrac-logger; do
  [[ -x "$build/bin/$b" ]] || { echo "soak: $build/bin/$b is not built (make build)" >&2; exit 2; }
done
echo "soak: ${seconds} s at 1 kHz, real time, every core stalled 20 ms a second; logs in $out" >&2
exec "$root/tests/netns-run" "$py" "$root/tests/faults/logger_stall.py" --seconds "$seconds" --port "$port" --out "$out"
