"""A scenario of another arm than the PUMA (robot: {urdf, tool_link}) in lockstep through both daemons and
hdrac-logger, once with HDRAC and once with DARAC; every joint-indexed field on the wire has the robot's
joint count, both logs replay bit for bit, and the scenario's verdict holds:
  unreachable: HDRAC comes to rest (joint-speed RMS over the last second < 0.01 rad/s) with a final error
    at most 1 mm above the smallest error DARAC reaches; DARAC keeps oscillating (RMS > 0.5 rad/s).
  selfmotion: HDRAC reaches the target within 1 mm and comes to rest (RMS < 0.01 rad/s) although the joints
    start with a velocity in the null space; DARAC's self-motion persists (RMS >= 10 x HDRAC's).
The plots and the 3D view are drawn from both logs.
With --real, HDRAC once more with --actuators real (drives that clip at the URDF's effort, the limit-aware
law): no command clipped, every torque within its effort, the log replayed bit for bit.
With --engine mujoco, every run has the plant in MuJoCo (the metrics must name it).
Usage: test_any_arm.py SCENARIO JOINTS unreachable|selfmotion [--real] [--engine ode|mujoco]"""
import os
import re
import subprocess
import sys

import numpy as np

from e2e import HDRAC, check, finish, launch, log_metrics, replay, workdir
from hdrac_tools import channels as CH, logread

scenario, joints, kind = sys.argv[1], int(sys.argv[2]), sys.argv[3]
real = "--real" in sys.argv[4:]
engine = sys.argv[sys.argv.index("--engine") + 1] if "--engine" in sys.argv[4:] else "ode"
d = workdir(f"any_arm_{scenario}" + ("" if engine == "ode" else f"_{engine}"))
logs, m = {}, {}
for scheme in ("hdrac", "darac"):
    logs[scheme] = f"{d}/{scenario}-{scheme}.lcmlog"
    check(launch(f"{scenario}.yaml", logs[scheme], "--scheme", scheme, "--engine", engine) == 0, f"{scheme}: launch exits 0")
    m[scheme] = log_metrics(logs[scheme])
    check(m[scheme]["engine"] == engine, f"{scheme}: the plant ran on {engine} ({m[scheme]['engine']})")
    log = logread.read_log(logs[scheme], None)
    sizes = {(ch, f): set(np.asarray(tab["num_joints"]).tolist()) | {np.asarray(tab[f]).shape[1]}
             for ch, tab, fields in ((CH.STATE, log.state, ("position", "velocity", "torque_applied")),
                                     (CH.COMMAND, log.command, ("torque",)),
                                     (CH.STATUS, log.status, ("qdd_command", "torque_command")))
             for f in fields}
    check(all(s == {joints} for s in sizes.values()), f"{scheme}: {joints} joints in every joint-indexed field ({sizes})")
    if kind == "selfmotion":
        qd0 = np.linalg.norm(log.state["velocity"][0])
        check(abs(qd0 - 0.5) < 1e-9, f"{scheme}: the run starts at 0.5 rad/s along the null space (|qd(0)| = {qd0:.12g})")

h, a = m["hdrac"], m["darac"]
for scheme, x in m.items():
    print(f"{scheme}: final error {x['final_error_m'] * 1e3:.4f} mm, smallest {x['min_error_m'] * 1e3:.4f} mm, "
          f"joint-speed RMS last 1 s {x['joint_speed_rms_last_1s_rad_s']:.3g} rad/s, "
          f"unanswered states {x['states_unanswered']}")
check(h["states_unanswered"] == 0 and a["states_unanswered"] == 0, "every state was answered")
check(h["joint_speed_rms_last_1s_rad_s"] < 0.01, "hdrac comes to rest: joint-speed RMS over the last second < 0.01 rad/s")
if kind == "unreachable":
    check(h["final_error_m"] <= a["min_error_m"] + 1e-3,
          f"hdrac's final error ({h['final_error_m']:.6f} m) <= the smallest darac reaches ({a['min_error_m']:.6f} m) + 1 mm")
    check(h["final_error_m"] > 0.05, "the target is beyond reach: hdrac rests more than 5 cm from it")
    check(a["joint_speed_rms_last_1s_rad_s"] > 0.5, "darac keeps oscillating: joint-speed RMS over the last second > 0.5 rad/s")
else:
    check(h["final_error_m"] < 1e-3, "hdrac reaches the target within 1 mm")
    check(a["joint_speed_rms_last_1s_rad_s"] >= 10 * h["joint_speed_rms_last_1s_rad_s"],
          "darac's self-motion persists: its joint-speed RMS over the last second >= 10 x hdrac's")

if real:
    logs["hdrac-real"] = f"{d}/{scenario}-hdrac-real.lcmlog"
    check(launch(f"{scenario}.yaml", logs["hdrac-real"], "--scheme", "hdrac", "--actuators", "real", "--engine", engine) == 0,
          "hdrac, real actuators: launch exits 0")
    r = log_metrics(logs["hdrac-real"])
    print(f"hdrac, real actuators: final error {r['final_error_m'] * 1e3:.4f} mm, joint-speed RMS last 1 s "
          f"{r['joint_speed_rms_last_1s_rad_s']:.3g} rad/s, peak |torque| / effort {max(r['peak_torque_over_effort']):.4f}, "
          f"scaled ticks {r['limit_scaled_ticks']}, clipped {r['commands_clipped']}")
    check(r["limits"] == "scale" and r["enforce_torque_limits"], "the run has limits: scale and drives that clip")
    check(r["commands_clipped"] == 0 and max(r["peak_torque_over_effort"]) <= 1.0,
          "the limit-aware law keeps every torque within the URDF's effort: no command clipped")
    check(r["limit_scaled_ticks"] > 0, "the law was scaled in some ticks")
    check(r["states_unanswered"] == 0, "every state was answered")

plots, page = f"{d}/plots", f"{d}/{scenario}.html"
r = subprocess.run([HDRAC, "plot", logs["hdrac"], logs["darac"], "-o", plots], capture_output=True, text=True, timeout=300)
check(r.returncode == 0 and os.path.isfile(f"{plots}/torques.png"), f"plot draws both logs ({r.stderr.strip()[-200:]})")
r = subprocess.run([HDRAC, "view", logs["hdrac"], logs["darac"], "-o", page], capture_output=True, text=True, timeout=300)
counts = set(re.findall(r'"num_joints": ?(\d+)', open(page).read())) if os.path.isfile(page) else set()
check(r.returncode == 0 and counts == {str(joints)}, f"view writes the page of both arms, {joints} joints ({counts}; "
      f"{r.stderr.strip()[-200:]})")

for scheme, log in logs.items():
    rc, out, text = replay(log)
    check(rc == 0 and out.get("bit_identical") and out.get("compared", 0) > 1000,
          f"{scheme}: replay recomputes {out.get('compared')} commands bit for bit ({text.strip()[:200]})")
finish()
