"""A synthetic hdrac run written as a real LCM event log (lcm.EventLog + the generated types), with
figures known in closed form, for the tests of the log tools. The daemons play no part.

Timeline (period 4 ms, t_k = k * 4 ms, k = 0..1000, 4 s):
- sing_N: three boundary touches: a dip to -2 mm (t 0.4), a dip to -4 mm, a rise to -8 mm (still inside the
  10 mm exit band), a dip to -1 mm (t 1.1; one touch with hysteresis, two without), then a jump from
  -20 mm to +20 mm between t = 1.500 and 1.504 (a touch by sign change alone); then +60 mm.
- wrist centre on the cylinder r_xy = sqrt(N^2 + 0.1501^2); from t = 2 only z moves: the error is
  0.1 exp(-(t - 2) / 0.25) m, plus 3 mm for 3.4 <= t < 3.5. First below 1 mm at t = 3.152, below for good
  from t = 3.500; final error 0.1 exp(-8) m.
- joint rates: A_i sin(2 pi 5 t), A = AMPLITUDES: RMS over (3, 4] is sqrt(sum A^2 / 2).
- states: seq = 1000 + k; k = 100, 101 and 500 dropped (2 gaps, 3 missing); k = 200 sent twice, the
  second flagged FLAG_RESEND; k = 10..19 flagged FLAG_TORQUE_CLIPPED; no command answers k = 300.
- status: compute_ns a permutation of 1000, 2000, ..., 998000 ns; rejected 0 then 2 from k = 600 (one
  rejected_seq, one rejected_out_of_range);
  overruns 0 then 7 from k = 900; faults = 1 for k = 700..704.
- with_timing: compute_ns on HDRAC_TIMING (0 in the status, as in lockstep), and HDRAC_PLANT_STATUS with
  rejected 0 then 3 from k = 800; without: compute_ns in the status.
- also: 1 message on OTHER_CHANNEL, 1 message on HDRAC_STATUS that is not a controller_status_t.
"""
import json
import math
import os
import sys

import numpy as np

BUILD = os.environ.get("HDRAC_BUILD_DIR")
if not BUILD:
    sys.exit("HDRAC_BUILD_DIR is not set (the build tree holding lcmtypes/hdrac)")
sys.path.insert(0, os.path.join(BUILD, "lcmtypes"))
sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))),
                                "tools"))

import lcm  # noqa: E402
from hdrac_tools import channels as CH  # noqa: E402
from hdrac import (cartesian_target_t, config_t, controller_status_t, controller_timing_t,  # noqa: E402
                   joint_state_t, joint_torque_t, plant_status_t)

R0 = 0.1501
PERIOD_US = 4000
STEPS = 1000
AMPLITUDES = [0.3, -0.2, 0.1, 0.5, 0.05, -0.5]
OMEGA = 2 * math.pi * 5
TAU = 0.25
Z_TARGET = 0.7
PHI_START, PHI_TARGET = 2.0, -0.6
DROPPED = {100, 101, 500}
N_KNOTS_T = [0.0, 0.4, 0.6, 0.9, 1.0, 1.1, 1.3, 1.5, 1.504, 1.8, 4.0]
N_KNOTS_V = [-0.10, -0.002, -0.03, -0.004, -0.008, -0.001, -0.05, -0.02, 0.02, 0.06, 0.06]
WALL0_US = 1_700_000_000_000_000

EXPECTED = {
    "boundary_touches": 3,
    "n_sign_changes": 1,
    "min_abs_N_m": 0.001,
    "final_N_m": 0.06,
    "first_within_1mm_s": 3.152,
    "time_to_1mm_s": 3.5,
    "final_error_m": 0.1 * math.exp(-8),
    "final_wrist_radius_m": math.hypot(0.06, R0),
    "final_circle_distance_m": math.hypot(0.06, R0) - R0,
    "min_circle_distance_m": math.hypot(0.001, R0) - R0,
    "joint_speed_rms_last_1s_rad_s": math.sqrt(sum(a * a for a in AMPLITUDES) / 2),
    "max_abs_qd4_last_1s_rad_s": 0.5 * math.sin(0.48 * math.pi),
    "max_abs_qd6_last_1s_rad_s": 0.5 * math.sin(0.48 * math.pi),
    "rejected": 5,
    "rejected_by": {"controller": 2, "plant": 3},
    "overruns": 7,
    "state_seq_gaps": 2,
    "state_seq_missing": 3,
    "state_repeats": 1,
    "states_unanswered": 1,
    "compute_ns": {"p50": 499500.0, "p99": 988030.0, "max": 998000.0, "mean": 499500.0},
    "messages": {CH.STATE: 999, CH.COMMAND: 997, CH.STATUS: 999, CH.CONFIG: 10,
                 CH.TARGET: 1, CH.TIMING: 998, CH.PLANT_STATUS: 998, "OTHER_CHANNEL": 1},
}


def t_of(k):
    return k * PERIOD_US / 1e6


def sing_n(t):
    return float(np.interp(t, N_KNOTS_T, N_KNOTS_V))


def error_of(t):
    if t < 2.0:
        return 0.1
    return 0.1 * math.exp(-(t - 2.0) / TAU) + (0.003 if 3.4 <= t < 3.5 else 0.0)


def wrist_center(t):
    n = sing_n(t)
    r = math.hypot(n, R0)
    phi = PHI_START + (PHI_TARGET - PHI_START) * min(t, 2.0) / 2.0
    return [r * math.cos(phi), r * math.sin(phi), Z_TARGET + error_of(t)]


def target_position():
    r = math.hypot(0.06, R0)
    return [r * math.cos(PHI_TARGET), r * math.sin(PHI_TARGET), Z_TARGET]


def write(path, prefix="", scheme="darac", damping="rho2", variant="dddlsm", with_config=True,
          realtime=False, status_scheme=None, config_duration=STEPS * PERIOD_US / 1e6,
          with_timing=True):
    """Writes the synthetic log; realtime: utime is wall time (µs since 1970) with jitter."""
    rng = np.random.default_rng(7)
    compute = (rng.permutation(STEPS + 1 - len(DROPPED)) + 1) * 1000
    log = lcm.EventLog(path, "w", overwrite=True)
    base = WALL0_US if realtime else 0

    def put(recv, channel, msg_bytes):
        log.write_event(recv, prefix + channel, msg_bytes)

    def jitter(k):
        return int(150 * math.sin(1.3 * k) + (2500 if k == 640 else 0)) if realtime else 0

    tgt = target_position()
    ci = 0
    for k in range(STEPS + 1):
        t = t_of(k)
        utime = base + k * PERIOD_US + jitter(k)
        recv = (WALL0_US + k * 1000) if not realtime else utime + 200
        if with_config and k % 250 == 0:
            for source in ("controller", "plant"):
                c = config_t()
                c.utime = utime
                c.source = source
                body = {"name": "synthetic", "duration": config_duration}
                if source == "controller":
                    body["controller"] = {"scheme": scheme, "variant": variant, "damping": damping,
                                          "task": "position", "period": PERIOD_US * 1e-6}
                else:
                    body["plant"] = {"physics_step": 0.00025}
                c.text = json.dumps(body)
                put(recv, CH.CONFIG, c.encode())
        if k == 0:
            m = cartesian_target_t()
            m.utime = utime
            m.position = tgt
            m.orientation = [1.0, 0.0, 0.0, 0.0]
            m.use_orientation = False
            put(recv, CH.TARGET, m.encode())
            put(recv, "OTHER_CHANNEL", b"not an hdrac message")
        if k in DROPPED:
            continue
        s = joint_state_t()
        s.utime = utime
        s.seq = 1000 + k
        s.num_joints = 6
        s.velocity = [a * math.sin(OMEGA * t) for a in AMPLITUDES]
        s.position = [0.1 * j - a / OMEGA * math.cos(OMEGA * t) for j, a in enumerate(AMPLITUDES)]
        s.torque_applied = [10.0 * math.sin(t + j) for j in range(6)]
        s.flags = joint_state_t.FLAG_TORQUE_CLIPPED if 10 <= k < 20 else 0
        put(recv, CH.STATE, s.encode())
        if k == 200:
            s.flags = joint_state_t.FLAG_RESEND
            put(recv + 1, CH.STATE, s.encode())
        if k != 300:
            c = joint_torque_t()
            c.utime = utime
            c.state_seq = s.seq
            c.num_joints = 6
            c.torque = list(s.torque_applied)
            c.flags = 0
            put(recv + 300, CH.COMMAND, c.encode())
        st = controller_status_t()
        st.utime = utime
        st.state_seq = s.seq
        st.scheme = status_scheme or scheme
        st.variant = variant
        st.damping = damping
        st.task = "position"
        wc = wrist_center(t)
        st.wrist_center = wc
        st.ee_position = [wc[0], wc[1], wc[2] + 0.14]
        st.ee_orientation = [1.0, 0.0, 0.0, 0.0]
        st.target_position = tgt
        st.target_orientation = [1.0, 0.0, 0.0, 0.0]
        st.position_error = math.dist(wc, tgt)
        st.orientation_error = 0.0
        n = sing_n(t)
        st.singular_values = [1.0, 0.8, 0.5, 0.3, 0.2, abs(n)]
        st.sing_M = 0.15
        st.sing_N = n
        st.sing_S5 = 0.5
        st.sigma_min = abs(n)
        st.rho_N = 0.02 * math.exp(-1250 * (abs(n) - 0.02) ** 2)
        st.rho = st.rho_N
        st.rho_M = 0.0
        st.rho_S5 = 0.0
        st.rho_r = 50.0 * max(0.0, 1 - abs(n) / 0.02)
        st.qdd_command = [0.0] * 6
        st.torque_command = list(s.torque_applied)
        st.compute_ns = 0 if with_timing else int(compute[ci])
        st.overruns = 7 if k >= 900 else 0
        st.rejected = 2 if k >= 600 else 0
        st.rejected_seq = st.rejected_out_of_range = 1 if k >= 600 else 0
        st.faults = controller_status_t.FAULT_STALE_STATE if 700 <= k <= 704 else 0
        put(recv + 350, CH.STATUS, st.encode())
        if with_timing:
            tm = controller_timing_t()
            tm.utime, tm.state_seq = utime, s.seq
            tm.compute_ns = int(compute[ci])
            tm.lateness_ns = 1000 * (k % 10)
            tm.latency_ns = 50000
            tm.overruns = st.overruns
            put(recv + 360, CH.TIMING, tm.encode())
            ps = plant_status_t()
            ps.utime, ps.seq, ps.mode, ps.flags = utime, s.seq, "realtime" if realtime else "lockstep", s.flags
            ps.rejected = 3 if k >= 800 else 0
            ps.rejected_non_finite = ps.rejected
            ps.commands_received = ps.commands_applied = k
            put(recv + 10, CH.PLANT_STATUS, ps.encode())
        ci += 1
        if k == 50:
            put(recv + 400, CH.STATUS, s.encode())
    log.close()
    return path
