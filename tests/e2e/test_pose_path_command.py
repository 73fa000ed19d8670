"""Oriented motions at run time, lockstep through both daemons: the Panda in the pose task (HDRAC, svd, rho2,
3 ms) holds its start pose until `tools/hdrac path` sends a waypoints block of one point with a tool
orientation (60 degrees about the vertical, slowly: 0.25 rad/s); while the tool turns,
`tools/hdrac target X Y Z --orientation W X Y Z` replaces it by a jerk-limited move to another pose (within
the default 3 m/s and 2.5 rad/s); once that one rests, a second `target` moves the tool back to the first
block's pose.

- Each motion starts from the controller's current set-point, mid-turn too: its logged from and
  from_orientation are the x_d and R_d of the tick before, and x_d and R_d move by no more than a tick's
  worth at the set-point's speed at the switch (JUMP_BOUND beyond it), and by no more than the limits allow
  on any tick.
- The mid-turn replacement starts with the set-point's velocity and acceleration too (logged as
  from_velocity, from_acceleration: the v_d and omega_d of the tick before): v_d and omega_d change at the
  switch by no more than a tick of the new motion's acceleration limits, where a start at rest stepped
  omega_d by 0.28 rad/s. The motions that start at rest (the first, and the last, sent once the second
  rests) log no rates and keep R_d on the geodesic from where they started to their point's orientation.
- The tool follows: the orientation tracking error (metrics' orientation_errors, the angle from the tool to
  R_d) below ORIENTATION_BOUND_RAD over the run, below 1 mrad over the last second, the position within 1 mm.
- The controller counts the three blocks received and used, the logged configurations carry them with the
  orientation they start from, and the log replays bit for bit.
- A second run replaces the same turn mid-way by a line: the line logs the turn's R_d, omega_d and limits and
  brings omega_d to rest within them (no tick changes it by more than 1 rad/s^2 x dt; it reaches 0 and stays
  there), the orientation tracking error after the switch stays below ORIENTATION_BOUND_RAD, and that log
  replays bit for bit too."""
import json
import os
import subprocess
import time

import numpy as np

from e2e import HDRAC, ROOT, URL, check, finish, log_metrics, replay, workdir
from hdrac_tools import logread, metrics

PERIOD = 0.003
# MEASURED (lockstep, 25 Dec 2026): with the replacement starting at rest, orientation tracking error max 13.0
# mrad (RMS 1.57 mrad), 0.12 s after the mid-turn replacement, where omega_d stepped by 0.28 rad/s (along another
# axis). Continuing from the set-point's velocity and acceleration: max 1.46-1.48 mrad (RMS 0.30 mrad), 0.11 s after
# it, omega_d changing there by 0.048 rad/s, one tick of the move's 17 rad/s^2; about what a turn at up to
# 2.5 rad/s that starts at rest leaves (1.36 mrad). Over the last second 8e-11 to 1.8e-9 rad and 1.5e-11 to
# 3.1e-10 m (two runs). The bound leaves 3x. With the replanned turn's limits on the norms (norm_limits): omega_d
# changes at the switch by 0.034 rad/s, max 1.378 to 1.385 mrad (two runs). The line that replaces the turn: with omega_d stepped to 0
# (the build before the line brought the turn to rest) 0.25 rad/s at the switch and max 11.8 mrad over the second
# after it; brought to rest, at most 0.003 rad/s a tick, at rest 0.351 s after the switch, max 0.097 to 0.101
# mrad (two runs; the turn before it 0.061 mrad).
ORIENTATION_BOUND_RAD = 0.005
JUMP_BOUND = 1e-4  # m and rad beyond a tick at the set-point's speed: Ruckig's first tick from rest is jerk dt^3 / 6 (4e-5)
MAX_ACCELERATION, MAX_ANGULAR_ACCELERATION = 9.0, 17.0  # the move's default limits, per axis
START_Q = [0.000365, -0.998724, 0.007292, -0.049978]
P1, Q1 = [0.55, 0.1, 0.45], [0.025305090, -0.868566036, -0.493046762, -0.043099702]
P2, Q2 = [0.45, -0.1, 0.5], [0.080878743, 0.942517782, -0.253227794, -0.202471095]
SLOW = 0.25  # rad/s: the first turn takes 4.3 s, simulated; lockstep goes at most 1.8 simulated s per wall s

d = workdir("pose_path_command")
log = f"{d}/panda-pose-command.lcmlog"
scenario = f"{d}/panda-hold.yaml"
with open(scenario, "w") as f:
    f.write(f"""name: panda-hold
duration: 14.0
robot: {{urdf: robot/panda.urdf, tool_link: tool}}
controller: {{scheme: hdrac, variant: svd, task: pose, damping: rho2, period: {PERIOD}, kp: 64, kd: 16, delta: 0.02}}
plant: {{physics_step: 0.00025}}
initial: {{joints: [0, -0.3, 0, -2.2, 0, 2.0, 0.8]}}
target: {{orientation: {START_Q}, use_orientation: true}}
""")
block = f"{d}/turn.yaml"
with open(block, "w") as f:
    f.write(f"kind: waypoints\npoints: [{P1 + Q1}]\nmax_velocity: 0.5\nmax_acceleration: 2.0\nmax_jerk: 20.0\n"
            f"max_angular_velocity: {SLOW}\nmax_angular_acceleration: 1.0\nmax_angular_jerk: 10.0\n")


def unit(q):
    q = np.atleast_2d(np.asarray(q, float))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def angle(a, b):
    """rad between orientations (rows of quaternions w x y z)"""
    a, b = unit(a), unit(b)
    diff = np.minimum(np.linalg.norm(a - b, axis=1), np.linalg.norm(a + b, axis=1))
    return 4.0 * np.arcsin(np.clip(diff / 2.0, 0.0, 1.0))


def target(p, q):
    return subprocess.run([HDRAC, "target", *map(str, p), "--orientation", *map(str, q), "--lcm-url", URL],
                          capture_output=True, text=True, timeout=60)


run = subprocess.Popen([HDRAC, "launch", scenario, "--log", log, "--lcm-url", URL, "-q"],
                       stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
time.sleep(1.5)
sent = subprocess.run([HDRAC, "path", block, "--lcm-url", URL], capture_output=True, text=True, timeout=60)
time.sleep(0.8)
moved = [target(P2, Q2)]
time.sleep(2.0)
moved.append(target(P1, Q1))
out, _ = run.communicate(timeout=300)
check(run.returncode == 0, f"launch exits 0 ({out.strip()[-300:]})")
check(sent.returncode == 0, f"tools/hdrac path exits 0 ({sent.stdout.strip()[-200:]}{sent.stderr.strip()[-200:]})")
for r, q in zip(moved, (Q2, Q1)):
    check(r.returncode == 0 and "HDRAC_TRAJECTORY" in r.stdout and json.dumps(q)[1:-1] in r.stdout,
          f"tools/hdrac target --orientation sends an oriented move ({r.stdout.strip()}{r.stderr.strip()})")

L = logread.read_log(log, None)
s, t = L.status, L.status_time()
used, received = int(s["trajectories_used"][-1]), int(s["trajectories_received"][-1])
check(used == 3 and received == 3, f"the controller received and used the three motions ({used} of {received})")
xd, qd, wd = s["desired_position"], s["desired_orientation"], s["desired_angular_velocity"]
switch = [int(np.argmax(s["trajectories_used"] >= k)) for k in (1, 2, 3)]
first = switch[0]
print(f"switches at {', '.join(f'{t[i]:.3f}' for i in switch)} s (ticks {switch})")
configs = [c["data"] for c in L.configs if c["source"] == "controller" and c["data"]]
starts = []  # each motion's block as the controller logged it, by its origin
for c in configs:
    b = c.get("trajectory")
    if b and b.get("kind") == "waypoints" and all(b.get("origin_utime") != o.get("origin_utime") for o in starts):
        starts.append(b)
check(len(starts) == 3 and all("from_orientation" in b for b in starts),
      f"the logged configurations carry three blocks, each with the orientation it starts from ({len(starts)})")
check(len(starts) == 3 and "from_velocity" not in starts[0] and "from_velocity" in starts[1]
      and "from_velocity" not in starts[2],
      f"only the mid-turn replacement logs the set-point's rates it starts with "
      f"({['from_velocity' in b for b in starts]})")
ends = [(P1, Q1), (P2, Q2), (P1, Q1)]
for k, (b, (p, q)) in enumerate(zip(starts, ends), 1):
    pt = np.array(b["points"], float)
    check(pt.shape == (1, 7) and np.allclose(pt[0], p + q, rtol=0, atol=1e-9),
          f"motion {k}'s block is its one point with the orientation, made unit ({pt.tolist()})")

check(first > 10 and np.all(np.linalg.norm(xd[:first] - xd[0], axis=1) == 0)
      and np.all(angle(qd[:first], START_Q) < 1e-6), "before the first motion: the start's pose held")
bounds = switch[1:] + [len(t)]
for k, (i, b, end, (p, q)) in enumerate(zip(switch, starts, bounds, ends), 1):
    dp, dq = float(np.linalg.norm(xd[i] - xd[i - 1])), float(angle(qd[i], qd[i - 1])[0])
    dw = float(np.linalg.norm(wd[i] - wd[i - 1]))
    print(f"motion {k}: on its first tick x_d moved {dp * 1e3:.6f} mm, R_d {dq * 1e3:.6f} mrad; omega_d changed "
          f"by {dw:.4f} rad/s (from {np.linalg.norm(wd[i - 1]):.4f})")
    check(angle(b["from_orientation"], qd[i - 1])[0] < 1e-12 and np.linalg.norm(np.array(b["from"]) - xd[i - 1]) < 1e-12,
          f"motion {k} starts from the set-point of the tick before (its logged from and from_orientation)")
    reach_p = float(np.linalg.norm(s["desired_velocity"][i - 1])) * PERIOD + JUMP_BOUND
    reach_q = float(np.linalg.norm(wd[i - 1])) * PERIOD + JUMP_BOUND
    check(dp < reach_p and dq < reach_q,
          f"motion {k}: no jump in x_d ({dp:.3g} m, at most {reach_p:.3g}) or R_d ({dq:.3g} rad, at most {reach_q:.3g})")
    seg = slice(i, end)
    if "from_velocity" in b:
        v0, a0 = np.array(b["from_velocity"]), np.array(b["from_acceleration"])
        check(np.array_equal(v0, np.concatenate([s["desired_velocity"][i - 1], wd[i - 1]])),
              f"motion {k} starts with the v_d and omega_d of the tick before (its logged from_velocity)")
        dv = float(np.linalg.norm(s["desired_velocity"][i] - s["desired_velocity"][i - 1]))
        bound_v, bound_w = np.sqrt(3) * MAX_ACCELERATION * PERIOD, np.sqrt(3) * MAX_ANGULAR_ACCELERATION * PERIOD
        check(dv <= bound_v + 1e-12 and dw <= bound_w + 1e-12,
              f"motion {k}: v_d changed by {dv:.4f} m/s (at most {bound_v:.4f}) and omega_d by {dw:.4f} rad/s "
              f"(at most {bound_w:.4f}) at the switch, from {np.linalg.norm(a0[3:]):.3f} rad/s^2")
        ends_on = angle(qd[end - 1], q)[0]
        check(ends_on < 1e-9, f"motion {k}: R_d comes to rest on its point's orientation ({ends_on:.3g} rad)")
    else:
        off = np.abs(angle(qd[seg], b["from_orientation"]) + angle(qd[seg], q) - angle(b["from_orientation"], q)[0])
        check(off.max() < 1e-9,
              f"motion {k}: R_d stays on the geodesic from there to its point's ({off.max():.3g} rad off)")
    rest = np.nonzero((angle(qd[seg], q) < 1e-9) & (np.linalg.norm(xd[seg] - p, axis=1) < 1e-12))[0]
    if k == 1:
        turned = float(angle(qd[switch[1] - 1], START_Q)[0] / angle(START_Q, Q1)[0])
        moving = float(np.linalg.norm(wd[switch[1] - 1]))
        check(len(rest) == 0 and 0.05 < turned < 0.95 and moving > 0.05,
              f"motion 1 is replaced mid-turn ({turned * 100:.1f} % turned, |omega_d| {moving:.3f} rad/s)")
    else:
        check(len(rest) > 10, f"motion {k}: R_d and x_d rest on its point's pose ({len(rest)} ticks)")
step_p = np.linalg.norm(np.diff(xd, axis=0), axis=1)
step_q = angle(qd[1:], qd[:-1])
check(step_p.max() <= np.sqrt(3) * 3.0 * PERIOD + 1e-9 and step_q.max() <= 2.5 * PERIOD + 1e-9,
      f"no tick moves x_d by more than sqrt(3) x 3 m/s x dt ({step_p.max() * 1e3:.3f} mm) or R_d by more than "
      f"2.5 rad/s x dt ({step_q.max() * 1e3:.3f} mrad)")
end_dq, end_dp = float(angle(qd[-1], Q1)[0]), float(np.linalg.norm(xd[-1] - P1))
check(end_dq < 1e-9 and end_dp < 1e-12, f"the set-point ends on the last target's pose ({end_dp:.3g} m, {end_dq:.3g} rad)")

m = log_metrics(log)
path = m.get("path", {})
last = t >= t[-1] - 1.0
th = metrics.orientation_errors(s)
e = np.linalg.norm(s["ee_position"] - xd, axis=1)
print("figures: " + json.dumps({
    "orientation_tracking_error_max_rad": path.get("orientation_tracking_error_max_rad"),
    "orientation_tracking_error_max_s": path.get("orientation_tracking_error_max_s"),
    "orientation_tracking_error_rms_rad": path.get("orientation_tracking_error_rms_rad"),
    "tracking_error_max_m": path.get("tracking_error_max_m"),
    "orientation_error_last_1s_max_rad": float(th[last].max()), "position_error_last_1s_max_m": float(e[last].max()),
    "end_tool_to_target_rad": float(angle(s["ee_orientation"][-1], Q1)[0]),
    "joint_speed_rms_last_1s": m.get("joint_speed_rms_last_1s_rad_s")}))
after = (t >= t[switch[1]]) & (t < t[switch[1]] + 0.5)
print(f"orientation tracking error over the 0.5 s after the mid-turn replacement: max {th[after].max() * 1e3:.3f} mrad "
      f"(before the switch {th[first:switch[1]].max() * 1e3:.3f} mrad)")
check(th[after].max() < ORIENTATION_BOUND_RAD,
      f"the orientation tracking error after the mid-turn replacement < {ORIENTATION_BOUND_RAD} rad "
      f"({th[after].max():.3g} rad)")
o_max = path.get("orientation_tracking_error_max_rad")
check(o_max is not None and th.max() == o_max, "metrics reports the orientation tracking error of the run-time motions")
check(o_max is not None and o_max < ORIENTATION_BOUND_RAD,
      f"the orientation tracking error over the run < {ORIENTATION_BOUND_RAD} rad ({o_max} rad at "
      f"{path.get('orientation_tracking_error_max_s')} s)")
check(th[last].max() < 1e-3, f"the orientation tracking error over the last second < 1 mrad ({th[last].max():.3g} rad)")
check(e[last].max() < 1e-3, f"the position tracking error over the last second < 1 mm ({e[last].max():.3g} m)")
rc, res, text = replay(log)
check(rc == 0 and res.get("bit_identical") and res.get("compared", 0) > 4600,
      f"the log replays bit for bit ({text.strip()[:200]})")
# A line that replaces the turn mid-way: the same start and turn, then `tools/hdrac path` of a line to P1. The
# line logs the turn's omega_d, omega_d' and R_d and brings the turn to rest within its limits (1 rad/s^2,
# 10 rad/s^3 here) while it moves: omega_d changes at the switch by at most a tick of that acceleration, reaches 0
# and stays there; the tool follows.
log2 = f"{d}/panda-pose-line.lcmlog"
line_block = f"{d}/line.yaml"
with open(line_block, "w") as f:
    f.write(f"kind: line\nto: {P1}\nduration: 2.0\n")
run = subprocess.Popen([HDRAC, "launch", scenario, "--log", log2, "--lcm-url", URL, "-q", "--duration", "8"],
                       stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
time.sleep(1.5)
sent = [subprocess.run([HDRAC, "path", block, "--lcm-url", URL], capture_output=True, text=True, timeout=60)]
time.sleep(0.8)
sent.append(subprocess.run([HDRAC, "path", line_block, "--lcm-url", URL], capture_output=True, text=True, timeout=60))
out, _ = run.communicate(timeout=300)
check(run.returncode == 0 and all(r.returncode == 0 for r in sent), f"the line run: launch and path exit 0 ({out.strip()[-300:]})")
L = logread.read_log(log2, None)
s, t = L.status, L.status_time()
qd, wd = s["desired_orientation"], s["desired_angular_velocity"]
check(int(s["trajectories_used"][-1]) == 2, f"the controller used the turn and the line ({int(s['trajectories_used'][-1])})")
first, i = (int(np.argmax(s["trajectories_used"] >= k)) for k in (1, 2))
lines = [c["data"]["trajectory"] for c in L.configs
         if c["source"] == "controller" and c["data"] and c["data"].get("trajectory", {}).get("kind") == "line"]
b = lines[-1] if lines else {}
check("from_orientation" in b and "from_velocity" in b and np.any(np.array(b["from_velocity"])[3:] != 0)
      and b.get("max_angular_acceleration") == 1.0,
      f"the line logs the turn's R_d, omega_d and its limits ({sorted(b)})")
w_before = float(np.linalg.norm(wd[i - 1]))
dw = float(np.linalg.norm(wd[i] - wd[i - 1]))
dq = float(angle(qd[i], qd[i - 1])[0])
steps = np.linalg.norm(np.diff(wd[i - 1:], axis=0), axis=1)
rest = np.nonzero(np.linalg.norm(wd[i:], axis=1) == 0)[0]
print(f"line: omega_d at the switch {w_before:.4f} rad/s, changed on its first tick by {dw:.3g} rad/s, R_d by "
      f"{dq * 1e3:.4f} mrad; largest change of omega_d between ticks {steps.max():.3g} rad/s; omega_d 0 from "
      f"{(rest[0] + 1) * PERIOD if len(rest) else float('nan'):.3f} s after the switch")
check(w_before > 0.05, f"the line replaces the turn mid-turn (|omega_d| {w_before:.3f} rad/s)")
check(steps.max() <= 1.0 * PERIOD * (1 + 1e-9) and dq < w_before * PERIOD + JUMP_BOUND,
      f"omega_d and R_d continuous at the switch and after ({steps.max():.3g} rad/s per tick, at most {PERIOD:.3g})")
check(len(rest) > 0 and np.all(np.linalg.norm(wd[i + rest[0]:], axis=1) == 0), "omega_d reaches 0 and stays there")
th = metrics.orientation_errors(s)
after = (t >= t[i]) & (t < t[i] + 1.0)
print(f"line: orientation tracking error over the 1 s after the switch max {th[after].max() * 1e3:.3f} mrad, over the "
      f"turn before it {th[first:i].max() * 1e3:.3f} mrad")
check(th[after].max() < ORIENTATION_BOUND_RAD, f"the orientation tracking error after the line's switch < "
      f"{ORIENTATION_BOUND_RAD} rad ({th[after].max():.3g} rad)")
rc, res, text = replay(log2)
check(rc == 0 and res.get("bit_identical"), f"the line run replays bit for bit ({text.strip()[:200]})")
finish()
