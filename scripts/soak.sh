#!/usr/bin/env bash
# make soak: log integrity over a long real-time run. Plant and controller at 1 kHz (scenarios/example2.yaml
# with controller.period=0.001), real time, lcm-logger recording every hdrac channel, for SOAK_SECONDS
# (default 600) inside a private network namespace (tests/netns-run). Then tests/faults/soak_check.py
# asserts zero seq gaps in the logged HDRAC_STATE and HDRAC_PLANT_STATUS, every state of the plant in the
# log (seq 0..last), every command the controller reports sending... and zero drops reported by the
# logger; it prints the figures as one JSON line. Exits non-zero on any failure.
#   SOAK_SECONDS=60 scripts/soak.sh         # a short run
#   HDRAC_BUILD_DIR=/tmp/b scripts/soak.sh  # another build tree
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build="${HDRAC_BUILD_DIR:-$root/build}"
seconds="${SOAK_SECONDS:-600}"
port="${SOAK_PORT:-17690}"
out="${SOAK_OUT:-$root/out/soak}"
py="$root/.venv/bin/python"
site="$("$py" -c 'import lcm,os;print(os.path.dirname(os.path.dirname(lcm.__file__)))')"
export HDRAC_BUILD_DIR="$build" HDRAC_SOURCE_DIR="$root" HDRAC_LCM_LOGGER="${HDRAC_LCM_LOGGER:-$site/bin/lcm-logger}"
mkdir -p "$out"
for b in hdrac-plant hdrac-controller; do
  [[ -x "$build/bin/$b" ]] || { echo "soak: $build/bin/$b is not built (make build)" >&2; exit 2; }
done
echo "soak: ${seconds} s at 1 kHz, real time, log $out/soak.lcmlog" >&2
exec "$root/tests/netns-run" "$py" "$root/tests/faults/soak_check.py" --seconds "$seconds" --port "$port" --out "$out"
