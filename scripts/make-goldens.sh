#!/usr/bin/env bash
# Regenerates the golden logs of tests/data/ (the log-replay regression tests): short lockstep runs of the
# paper's scenarios, trimmed to what a replay reads (HDRAC_STATE, HDRAC_COMMAND and the controller's
# HDRAC_CONFIG). A change meant to alter the controller's output regenerates them in the same commit,
# saying why. Usage: scripts/make-goldens.sh [NAME...]   (after make build; default: every golden)
# The runs use glibc's baseline x86-64 libm variants, as tests/replay does when it replays them: libm's
# FMA/AVX2 variants, picked by CPU, differ in the last bit now and then, which would tie the goldens to
# the CPU that recorded them.
set -euo pipefail
export GLIBC_TUNABLES=glibc.cpu.hwcaps=-AVX,-AVX2,-FMA,-FMA4
cd "$(dirname "$0")/.."
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
URL="udpm://239.255.76.67:7688?ttl=0"
# name | scenario | flags (each 0.45 s of simulated time: 150 periods, the boundary reached in 1 and 2)
RUNS="example1-hdrac|example1|--scheme hdrac
example2-hdrac|example2|--scheme hdrac
example2-darac|example2|--scheme darac
example2-hdrac-svd|example2|--scheme hdrac --variant svd
example2-darac-dlsm|example2|--scheme darac --variant dlsm
example3-hdrac-pose|example3|--scheme hdrac
example4-drrac|example4|--scheme drrac
example5-rho3|example5|--scheme hdrac --damping rho3
example3-rac-0.3s|example3|--scheme rac --duration 0.3"
# (RAC only for the first 0.3 s of example 3, far from the wrist singularity: at a singularity RAC diverges
# — q' of hundreds of rad/s, the paper's point — and the controller then refuses the states)
WANT=("$@")
while IFS='|' read -r name scenario flags; do
  ((${#WANT[@]} == 0)) || [[ " ${WANT[*]} " == *" $name "* ]] || continue
  # shellcheck disable=SC2086
  tests/netns-run tools/hdrac launch "scenarios/$scenario.yaml" --duration 0.45 $flags --lcm-url "$URL" \
    --log "$TMP/$name.lcmlog" -q 2>"$TMP/err" || { cat "$TMP/err" >&2; exit 1; }
  .venv/bin/python - "$TMP/$name.lcmlog" "tests/data/$name.lcmlog" <<'PY'
import sys
import lcm
sys.path[:0] = ["build/lcmtypes", "tools"]
from hdrac import config_t
from hdrac_tools import channels
keep = {channels.STATE, channels.COMMAND}
src, dst = lcm.EventLog(sys.argv[1], "r"), lcm.EventLog(sys.argv[2], "w", overwrite=True)
n = 0
for ev in src:
    if ev.channel in keep or (ev.channel == channels.CONFIG and config_t.decode(ev.data).source == "controller"):
        dst.write_event(ev.timestamp, ev.channel, ev.data)
        n += 1
dst.close()
print(f"{sys.argv[2]}: {n} events")
PY
done <<< "$RUNS"

# A motion replaced at run time: the log of tests/e2e/test_pose_path_command.py (the Panda's tool turning
# when `tools/hdrac target --orientation` replaces the turn mid-way, continuing from the set-point's
# velocity and acceleration), cut from the controller configuration republished before the replacement to
# 0.5 s after it.
name=panda-pose-replaced-midturn
if ((${#WANT[@]} == 0)) || [[ " ${WANT[*]} " == *" $name "* ]]; then
  HDRAC_LCM_URL="$URL" tests/netns-run .venv/bin/python tests/e2e/test_pose_path_command.py \
    >"$TMP/err" 2>&1 || { cat "$TMP/err" >&2; exit 1; }
  .venv/bin/python - build/test-output/pose_path_command/panda-pose-command.lcmlog "tests/data/$name.lcmlog" <<'PY'
import json
import sys
import lcm
sys.path[:0] = ["build/lcmtypes", "tools"]
from hdrac import config_t, joint_state_t
from hdrac_tools import channels
events = list(lcm.EventLog(sys.argv[1], "r"))
configs = [(i, json.loads(config_t.decode(ev.data).text)) for i, ev in enumerate(events)
           if ev.channel == channels.CONFIG and config_t.decode(ev.data).source == "controller"]
switch = next(k for k, (i, c) in enumerate(configs) if "from_velocity" in c.get("trajectory", {}))
first, end_utime = configs[switch - 1][0], configs[switch][1]["trajectory"]["origin_utime"] + 500000
dst, n = lcm.EventLog(sys.argv[2], "w", overwrite=True), 0
for ev in events[first:]:
    if ev.channel == channels.STATE and joint_state_t.decode(ev.data).utime > end_utime:
        break
    if ev.channel in (channels.STATE, channels.COMMAND) or (
            ev.channel == channels.CONFIG and config_t.decode(ev.data).source == "controller"):
        dst.write_event(ev.timestamp, ev.channel, ev.data)
        n += 1
dst.close()
print(f"{sys.argv[2]}: {n} events")
PY
fi
ls -la tests/data
