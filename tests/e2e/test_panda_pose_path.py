"""A Panda path that turns the tool while it moves, in lockstep through both daemons
(scenarios/panda-pose-path.yaml: pose task, HDRAC, svd, rho2, 3 ms): waypoints with orientations, a 60 and
a 94 degree turn timed with the moves by Ruckig, then back to the start's pose.

- The law tracks R_d(t): HDRAC_STATUS's desired_orientation turns by at least 60 degrees on the first
  segment, and the orientation tracking error (metrics: path.orientation_tracking_error_max_rad, the angle
  from the tool to R_d over the run) stays below ORIENTATION_BOUND_RAD; the position tracking error below
  POSITION_BOUND_M. The bounds are the measured maxima with room (MEASURED below).
- At rest at the end: joint-speed RMS over the last second below 0.01 rad/s, the tool within 1 mm and 1 mrad
  of the final pose.
- The log replays bit for bit (hdrac-replay).
- The same under --actuators real: 0 commands clipped, 0 joint-limit hits, the same bounds."""
import json

import numpy as np

from e2e import check, finish, launch, log_metrics, replay, workdir
from hdrac_tools import logread

# MEASURED (lockstep, 25 Dec 2026): orientation tracking error max 0.360 mrad (RMS 0.177 mrad, at 6.53 s,
# in the 94 degree turn), position 0.124 mm (RMS 0.041 mm); --actuators real the same to 1e-13 (no factor
# of the limit-aware law below 1). The bounds leave about 3x and 4x for another libm or physics step. For
# scale: without the feed-forward of omega_d (the orientation regulated to R_d with omega_d = 0) the error
# dynamics settle at K_P e = K_D omega, a lag of K_D / K_P x 1 rad/s = 0.25 rad on these turns, 250x the bound.
ORIENTATION_BOUND_RAD = 1e-3
POSITION_BOUND_M = 5e-4
END_POINT = np.array([0.484047, 0.0, 0.412630])
END_Q = np.array([0.000365, -0.998724, 0.007292, -0.049978])
END_Q /= np.linalg.norm(END_Q)

d = workdir("panda_pose_path")


def angle(a, b):
    """rad between two orientations (rows of unit quaternions w x y z)"""
    a, b = np.atleast_2d(a), np.atleast_2d(b)
    diff = np.minimum(np.linalg.norm(a - b, axis=1), np.linalg.norm(a + b, axis=1))
    return 4.0 * np.arcsin(np.clip(diff / 2.0, 0.0, 1.0))


def judge(tag, flags):
    log = f"{d}/panda-pose-path-{tag}.lcmlog"
    check(launch("panda-pose-path.yaml", log, *flags) == 0, f"{tag}: launch exits 0")
    L = logread.read_log(log, None)
    m = log_metrics(log)
    s = L.status
    qd0 = s["desired_orientation"][0]
    turned = float(angle(s["desired_orientation"], qd0).max())
    peak_w = float(np.linalg.norm(s["desired_angular_velocity"], axis=1).max())
    path = m.get("path", {})
    o_max, o_rms = path.get("orientation_tracking_error_max_rad"), path.get("orientation_tracking_error_rms_rad")
    p_max = path.get("tracking_error_max_m")
    end_err = float(np.linalg.norm(s["ee_position"][-1] - END_POINT))
    end_rot = float(angle(s["ee_orientation"][-1], END_Q)[0])
    rms = m.get("joint_speed_rms_last_1s_rad_s")
    print(f"{tag}: " + json.dumps({"desired_turn_max_rad": turned, "desired_omega_peak_rad_s": peak_w,
                                   "orientation_tracking_error_max_rad": o_max, "orientation_tracking_error_rms_rad": o_rms,
                                   "orientation_tracking_error_max_s": path.get("orientation_tracking_error_max_s"),
                                   "tracking_error_max_m": p_max, "tracking_error_rms_m": path.get("tracking_error_rms_m"),
                                   "end_error_m": end_err, "end_error_rad": end_rot, "joint_speed_rms_last_1s": rms,
                                   "commands_clipped": m.get("commands_clipped"), "joint_limit_hits": m.get("joint_limit_hits"),
                                   "peak_speed_over_velocity": m.get("peak_speed_over_velocity")}))
    check(turned >= np.radians(60) - 1e-6, f"{tag}: R_d turns the tool by >= 60 degrees ({np.degrees(turned):.2f})")
    check(peak_w > 0.5, f"{tag}: omega_d is fed forward ({peak_w:.3f} rad/s at its peak)")
    check(o_max is not None and o_max < ORIENTATION_BOUND_RAD,
          f"{tag}: orientation tracking error max {o_max} rad < {ORIENTATION_BOUND_RAD}")
    check(p_max is not None and p_max < POSITION_BOUND_M, f"{tag}: position tracking error max {p_max} m < {POSITION_BOUND_M}")
    check(rms is not None and rms < 0.01, f"{tag}: at rest at the end: joint-speed RMS over the last second {rms} rad/s < 0.01")
    check(end_err < 1e-3 and end_rot < 1e-3, f"{tag}: on the final pose ({end_err * 1e3:.4f} mm, {end_rot * 1e3:.4f} mrad)")
    rc, out, text = replay(log)
    check(rc == 0 and out.get("bit_identical") and out.get("compared", 0) > 1000,
          f"{tag}: the log replays bit for bit ({text.strip()[:120]})")
    return m


judge("hdrac", ["--scheme", "hdrac"])
r = judge("hdrac-real", ["--scheme", "hdrac", "--actuators", "real"])
clipped, hits = r.get("commands_clipped"), r.get("joint_limit_hits")
check(clipped == 0, f"hdrac-real: no command clipped ({clipped})")
check(hits == 0, f"hdrac-real: no joint-limit hit ({hits})")
finish()
