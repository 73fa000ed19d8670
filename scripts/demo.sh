#!/usr/bin/env bash
# The main job: example 2 of the paper (target outside the workspace) run by both daemons in lockstep,
# once with HDRAC and once with DARAC, logged by hdrac-logger, plotted, shown in 3D (one HTML page), measured and
# replayed bit for bit.
# All LCM traffic stays inside a private network namespace (tests/netns-run).
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=out/demo
mkdir -p "$OUT"
for prog in build/bin/hdrac-plant build/bin/hdrac-controller build/bin/hdrac-replay; do
  [[ -x $prog ]] || { echo "hdrac demo: $prog is not built yet (see the open issues); nothing to run" >&2; exit 1; }
done
PORT=${HDRAC_DEMO_PORT:-7667}
URL="udpm://239.255.76.67:$PORT?ttl=0"
for scheme in hdrac darac; do
  log=$OUT/example2-$scheme.lcmlog
  echo "[demo] example 2, $scheme: tools/hdrac launch scenarios/example2.yaml --scheme $scheme --log $log"
  tests/netns-run tools/hdrac launch scenarios/example2.yaml --scheme "$scheme" --lockstep --log "$log" --lcm-url "$URL"
done
echo "[demo] plots:"
tools/hdrac plot "$OUT/example2-hdrac.lcmlog" "$OUT/example2-darac.lcmlog" -o "$OUT/plots" | sed 's/^/  /'
echo "[demo] 3D view, HDRAC and DARAC side by side (a self-contained page: open it in a browser):"
tools/hdrac view "$OUT/example2-hdrac.lcmlog" "$OUT/example2-darac.lcmlog" -o "$OUT/example2.html" | sed 's/^/  /'
echo "[demo] summary:"
for scheme in hdrac darac; do
  log=$OUT/example2-$scheme.lcmlog
  tools/hdrac metrics "$log" > "$OUT/example2-$scheme.metrics.json"
  .venv/bin/python - "$scheme" "$OUT/example2-$scheme.metrics.json" <<'PY'
import json, sys
scheme, path = sys.argv[1], sys.argv[2]
m = json.load(open(path))
def g(k, fmt="{:.4g}"):
    v = m.get(k)
    return "n/a" if v is None else fmt.format(v)
print(f"  {scheme:6s} final error {g('final_error_m')} m"
      f" | joint-speed RMS over the last second {g('joint_speed_rms_last_1s_rad_s')} rad/s"
      f" | boundary touches {g('boundary_touches', '{}')} | N sign changes {g('n_sign_changes', '{}')}"
      f" | distance from the N = 0 circle {g('final_circle_distance_m')} m")
PY
  tools/hdrac replay "$log" | sed 's/^/  replay: /'
done
echo "[demo] logs, metrics, plots and the 3D view ($OUT/example2.html) are in $OUT/"
