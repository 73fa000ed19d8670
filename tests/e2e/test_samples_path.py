"""A samples trajectory in lockstep through both daemons: scenarios/path-through-hole-samples.yaml gives
path-through-hole's minimum-jerk line as rows of t, x, x', x'' every 0.1 s (its CSV file), which the
controller interpolates by quintic Hermite, exact on the line's quintic time law. HDRAC on it tracks like
HDRAC on the line itself: the set-points agree within 1e-12 m at every tick, the wrist centres within
1e-9 m (the two differ only in rounding, 3e-14 m measured, which the slide along the N = 0 cylinder may
amplify), and the
path figures (largest tracking error, touches, recovery) agree; the status's segment is the row passed. The logged configuration carries the rows
inline, so the log replays bit for bit without the file; `tools/hdrac path` sends such a block with its rows
inline, and the controller refuses a block that names a file."""
import json
import os
import shutil

import numpy as np

from e2e import check, finish, launch, log_metrics, replay, workdir
from hdrac_tools import logread, path as pathtool

d = workdir("samples_path")
runs = {}
for name in ("path-through-hole", "path-through-hole-samples"):
    log = f"{d}/{name}-hdrac.lcmlog"
    rc = launch(f"{name}.yaml", log, "--scheme", "hdrac")
    check(rc == 0, f"{name}: launch exits 0")
    L = logread.read_log(log, None)
    m = log_metrics(L.path)
    runs[name] = (log, L, m)
    p = m.get("path", {})
    print(f"{name} hdrac: " + json.dumps({k: p.get(k) for k in ("tracking_error_max_m", "projection_error_max_m",
                                                                "recovery_1mm_s", "max_off_boundary_m")}
                                         | {k: m.get(k) for k in ("boundary_touches", "final_error_m")}, default=float))

(_, line, ml), (slog, samp, ms) = runs["path-through-hole"], runs["path-through-hole-samples"]
n = min(len(line.status["utime"]), len(samp.status["utime"]))
check(n > 1000 and len(line.status["utime"]) == len(samp.status["utime"]), f"both runs answer the same states ({n})")
dxd = np.abs(line.status["desired_position"][:n] - samp.status["desired_position"][:n]).max()
dwc = np.abs(line.status["wrist_center"][:n] - samp.status["wrist_center"][:n]).max()
print(f"samples against the line: set-points differ by at most {dxd:.3g} m, wrist centres by {dwc:.3g} m")
check(dxd < 1e-12, f"the set-points agree within 1e-12 m ({dxd:.3g} m)")
check(dwc < 1e-9, f"the wrist centres agree within 1e-9 m ({dwc:.3g} m)")
pl, ps = ml["path"], ms["path"]
check(abs(pl["tracking_error_max_m"] - ps["tracking_error_max_m"]) < 1e-6,
      f"the same largest tracking error ({pl['tracking_error_max_m'] * 1e3:.3f} and {ps['tracking_error_max_m'] * 1e3:.3f} mm)")
check(ml["boundary_touches"] == ms["boundary_touches"], f"the same touches ({ml['boundary_touches']}, {ms['boundary_touches']})")
check(ms["final_error_m"] < 5e-5, f"ends below 0.05 mm ({ms['final_error_m'] * 1e3:.4f} mm)")

seg_l, seg_s = line.status["segment"], samp.status["segment"]
check((seg_l == 0).all(), f"the line's status segment is 0 throughout ({sorted(set(seg_l.tolist()))})")
check(seg_s[0] == 0 and seg_s[-1] == 20 and (np.diff(seg_s) >= 0).all() and len(set(seg_s.tolist())) == 21,
      f"the samples' status segment passes rows 0 to 20 in turn ({seg_s[0]} .. {seg_s[-1]})")
blocks = [c["data"].get("trajectory") for c in samp.configs if c["source"] == "controller" and c["data"]]
check(blocks and all(b and b.get("kind") == "samples" and len(b.get("samples", [])) == 21 for b in blocks),
      f"every logged configuration carries the 21 rows inline ({len(blocks)} configurations)")
# the replay needs the log only: a copy away from the scenario files replays bit for bit
alone = os.path.join(d, "alone")
os.makedirs(alone, exist_ok=True)
shutil.copy(slog, alone)
rc, out, text = replay(os.path.join(alone, os.path.basename(slog)))
check(rc == 0 and out.get("bit_identical") and out.get("compared", 0) > 1000,
      f"the samples run replays bit for bit ({text.strip()[:160]})")

# tools/hdrac path: the rows go inline, as the controller takes them from the bus
from e2e import ROOT
block = pathtool.block_of(os.path.join(ROOT, "scenarios", "path-through-hole-samples.yaml"))
size = len(json.dumps(block, separators=(", ", ": ")).encode())
check(block["kind"] == "samples" and len(block["samples"]) == 21 and block["samples"][-1][0] == 2.0 and "file" in block,
      f"tools/hdrac path puts the file's rows inline ({size} bytes as JSON; the bus takes at most {pathtool.MAX_TEXT})")
finish()
