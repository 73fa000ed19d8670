"""A Panda path in lockstep through both daemons (scenarios/panda-path.yaml: pose task, tool orientation
held, svd, rho2, 3 ms): waypoints from the start's tool point to a reachable point, out to one beyond
reach, back to the reachable point and to the start, the set-point resting 2 s on each (trajectory.dwell).

- HDRAC is at rest at every waypoint it can reach: the joint-speed RMS over the last second of each rest
  is below 0.01 rad/s, and the tool point is within 1 mm of the waypoint. At the point beyond reach the
  same figures are reported (it rests on the boundary, not on the point).
- No null-space drift. At rest on a pose the six task coordinates are held, so any joint motion left is
  self-motion of the 7-joint arm in the Jacobian's null space, which no task holds and HDRAC damps at
  rho_r = 1/dt: over the last second of the final rest the joints move by less than 1 mrad each. How far
  the joints end from where they started, back on the starting pose, is reported (the path out and back
  may leave the redundant arm elsewhere on its self-motion manifold; nothing in the law restores it).
- The same run under --actuators real: 0 commands clipped, every |qdot_i| <= 1.01 x its URDF velocity;
  each joint's range of positions from the log against its URDF range is reported (a joint beyond its
  range is a figure here, not a failure). Both logs replay bit for bit."""
import json
import xml.etree.ElementTree as ET

import numpy as np

from e2e import ROOT, check, finish, launch, log_metrics, replay, workdir
from hdrac_tools import logread

d = workdir("panda_path")
points = [np.array(p) for p in ([0.55, 0.1, 0.45], [1.2, 0.0, 0.4], [0.55, 0.1, 0.45], [0.484047, 0.0, 0.412630])]
reachable = [True, False, True, True]
urdf = ET.parse(f"{ROOT}/robot/panda.urdf").getroot()
limits = [j.find("limit") for j in urdf.iter("joint") if j.get("type") in ("revolute", "continuous")][:7]
lower = np.array([float(l.get("lower")) for l in limits])
upper = np.array([float(l.get("upper")) for l in limits])


def rests(L):
    """Per waypoint, the status rows of the last second of its rest (set-point on it, at rest)."""
    s = L.status
    t = L.status_time()
    seg, xd, vd = s["segment"], s["desired_position"], s["desired_velocity"]
    out = []
    for k in range(len(points)):
        on = np.flatnonzero((seg == k) & (np.linalg.norm(xd - points[k], axis=1) < 1e-12) & (np.abs(vd).max(axis=1) == 0))
        if not len(on):
            out.append(None)
            continue
        end = t[on[-1]]
        out.append(on[t[on] > end - 1.0])
    return out


def judge(tag, flags):
    log = f"{d}/panda-path-{tag}.lcmlog"
    rc = launch("panda-path.yaml", log, *flags)
    check(rc == 0, f"{tag}: launch exits 0")
    L = logread.read_log(log, None)
    m = log_metrics(log)
    s = L.status
    qd_status_t = L.status_time()
    st_t = L.state_time()
    windows = rests(L)
    figs = []
    for k, w in enumerate(windows):
        if w is None or len(w) < 300:
            check(False, f"{tag}: waypoint {k + 1}: a rest of at least 1 s in the log")
            figs.append(None)
            continue
        t0, t1 = qd_status_t[w[0]], qd_status_t[w[-1]]
        rows = (st_t >= t0) & (st_t <= t1)
        qd = L.state["velocity"][rows]
        rms = float(np.sqrt(np.mean(qd ** 2)))
        err = float(np.linalg.norm(s["ee_position"][w[-1]] - points[k]))
        figs.append({"waypoint": k + 1, "rest_s": [round(float(t0), 3), round(float(t1), 3)], "qd_rms": rms,
                     "tool_to_point_mm": err * 1e3, "orientation_error_rad": float(s["orientation_error"][w[-1]])})
        if reachable[k]:
            check(rms < 0.01, f"{tag}: at rest at waypoint {k + 1}: joint-speed RMS over its last second {rms:.3g} rad/s < 0.01")
            check(err < 1e-3, f"{tag}: the tool point within 1 mm of waypoint {k + 1} ({err * 1e3:.4f} mm)")
    print(f"{tag} rests: " + json.dumps(figs))
    q = L.state["position"]
    last = windows[-1]
    if last is not None and len(last) >= 300:
        rows = (st_t >= qd_status_t[last[0]]) & (st_t <= qd_status_t[last[-1]])
        drift = float(np.abs(q[rows][-1] - q[rows][0]).max())
        check(drift < 1e-3, f"{tag}: no null-space drift: over the last second on the start pose each joint moves "
                            f"less than 1 mrad ({drift * 1e3:.4f} mrad)")
        print(f"{tag}: back on the start pose the joints are {np.round(q[rows][-1] - q[0], 4).tolist()} rad from "
              f"where they started (largest {np.abs(q[rows][-1] - q[0]).max():.4f} rad)")
    below = np.maximum(lower - q.min(axis=0), 0)
    above = np.maximum(q.max(axis=0) - upper, 0)
    print(f"{tag}: joint ranges over the run (rad): " + json.dumps(
        [{"joint": i + 1, "min": round(float(q[:, i].min()), 4), "max": round(float(q[:, i].max()), 4),
          "urdf": [lower[i], upper[i]], "beyond": round(float(max(below[i], above[i])), 4)} for i in range(7)]))
    print(f"{tag}: joints beyond their URDF range: {int(((below > 0) | (above > 0)).sum())} "
          f"(largest excess {max(below.max(), above.max()):.4f} rad)")
    rc, out, text = replay(log)
    check(rc == 0 and out.get("bit_identical") and out.get("compared", 0) > 1000, f"{tag}: the log replays bit for bit ({text.strip()[:120]})")
    return m


judge("hdrac", ["--scheme", "hdrac"])
r = judge("hdrac-real", ["--scheme", "hdrac", "--actuators", "real"])
clipped, speed = r.get("commands_clipped"), r.get("peak_speed_over_velocity")
print(f"hdrac-real: commands clipped {clipped}, peak |qd|/velocity {speed}, peak |tau|/effort {r.get('peak_torque_over_effort')}")
check(clipped == 0, f"hdrac-real: no command clipped ({clipped})")
check(speed is not None and max(speed) <= 1.01, f"hdrac-real: every |qd_i| <= 1.01 x its limit ({max(speed or [0]):.4f})")
finish()
