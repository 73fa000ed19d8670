"""tools/hdrac path and target at run time, lockstep through both daemons: example 1 runs to its step target
while a waypoints block (one point, 1 m/s) is sent on HDRAC_TRAJECTORY, three times 0.4 s apart, and later
`tools/hdrac target X Y Z` (a jerk-limited move by default, 3 m/s). The controller replaces the step by the
motion from its current set-point (with its velocity and acceleration), then that motion by the next: the
set-point never jumps, nor does its velocity (at most
sqrt(3) x 3 m/s x 3 ms per tick, against the step's 0.47 m), rests on the first point, the wrist centre
ends on the second, the logged configurations carry both blocks, the status counts them, and the log
replays bit for bit."""
import os
import subprocess
import time

import numpy as np

from e2e import HDRAC, ROOT, URL, check, finish, replay, workdir
from hdrac_tools import logread

d = workdir("path_command")
log = f"{d}/example1-path.lcmlog"
block = f"{d}/waypoint.yaml"
with open(block, "w") as f:
    f.write("kind: waypoints\npoints: [[0.3, 0.1, 0.5]]\nmax_velocity: 1.0\n")
goal1, goal = np.array([0.3, 0.1, 0.5]), np.array([0.25, 0.2, 0.55])
run = subprocess.Popen([HDRAC, "launch", os.path.join(ROOT, "scenarios", "example1.yaml"), "--log", log,
                        "--lcm-url", URL, "-q", "--duration", "10"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                       text=True)
sent = []
for delay in (1.0, 0.4, 0.4):
    time.sleep(delay)
    r = subprocess.run([HDRAC, "path", block, "--lcm-url", URL], capture_output=True, text=True, timeout=60)
    sent.append(r.returncode)
time.sleep(0.6)
r = subprocess.run([HDRAC, "target", *map(str, goal), "--lcm-url", URL], capture_output=True, text=True, timeout=60)
check(r.returncode == 0 and "HDRAC_TRAJECTORY" in r.stdout, f"tools/hdrac target sends a move ({r.stdout.strip()})")
out, _ = run.communicate(timeout=300)
check(run.returncode == 0, f"launch exits 0 ({out.strip()[-300:]})")
check(sent == [0, 0, 0], f"tools/hdrac path exits 0 each time ({sent})")

L = logread.read_log(log, None)
s, t = L.status, L.status_time()
used = int(s["trajectories_used"][-1])
check(used >= 2 and int(s["trajectories_received"][-1]) == used,
      f"the controller applied the trajectories it received ({used} of {int(s['trajectories_received'][-1])})")
blocks = [c["data"].get("trajectory") for c in L.configs if c["source"] == "controller" and c["data"]]
points = [b.get("points") for b in blocks if b]
check([[0.3, 0.1, 0.5]] in points and [goal.tolist()] in points and all("origin_utime" in b for b in blocks if b),
      f"the logged configurations carry both blocks with their origins ({points})")
xd = s["desired_position"]
step = np.linalg.norm(np.diff(xd, axis=0), axis=1)
first = int(np.argmax(np.linalg.norm(xd - xd[0], axis=1) > 0))
print(f"set-point: {xd[0].tolist()} until {t[first]:.3f} s, largest step between ticks {step.max() * 1e3:.3f} mm, "
      f"final {xd[-1].tolist()}; wrist centre final {s['wrist_center'][-1].tolist()}")
check(first > 0 and np.allclose(xd[:first], [0.15, -0.15, 0.6]), "before the path: the step target")
check(step.max() <= 3.0 * 0.003 * np.sqrt(3) + 1e-9,
      f"the set-point never jumps: at most sqrt(3) x 3 m/s x 3 ms per tick ({step.max() * 1e3:.3f} mm)")
vd = s["desired_velocity"]
switches = np.nonzero(np.diff(s["trajectories_used"]) > 0)[0] + 1
dv = [float(np.linalg.norm(vd[i] - vd[i - 1])) for i in switches]
moving = [float(np.linalg.norm(vd[i - 1])) for i in switches]
print(f"at the {len(switches)} switches v_d was {[round(x, 4) for x in moving]} m/s and changed by "
      f"{[round(x, 4) for x in dv]} m/s")
check(len(switches) == used and max(dv) <= np.sqrt(3) * 9.0 * 0.003 + 1e-12,
      f"v_d changes at a switch by at most a tick of the default 9 m/s^2 per axis ({max(dv):.4f} m/s)")
rest1 = np.nonzero(np.linalg.norm(xd - goal1, axis=1) < 1e-12)[0]
check(len(rest1) > 10, f"the set-point rests on the path's point before the move ({len(rest1)} ticks)")
check(np.linalg.norm(xd[-1] - goal) < 1e-12, "the set-point ends on the new point")
err = np.linalg.norm(s["wrist_center"][-1] - goal)
check(err < 1e-3, f"the wrist centre ends within 1 mm of it ({err * 1e3:.4f} mm)")
rc, res, text = replay(log)
check(rc == 0 and res.get("bit_identical") and res.get("compared", 0) > 3300,
      f"the log replays bit for bit ({text.strip()[:200]})")
finish()
