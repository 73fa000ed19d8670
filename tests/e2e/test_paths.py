"""The PUMA's two reference paths in lockstep through both daemons (wrist-centre task, dddlsm, rho2, 3 ms):
the controller evaluates the scenario's trajectory every tick and feeds x_d, x_d' and x_d'' into a*.

path-through-hole: example 1's start to its target as a minimum-jerk line over 2 s, 115 mm into the
infeasible N = 0 cylinder. RAC diverges (or the plant faults) within 0.1 s of x_d leaving the reachable
set; HDRAC touches the cylinder at most twice, stays within 3 mm of it while x_d is inside, has a largest
tracking error of 181 mm +- 5 %, and is back within 1 mm at most 1 s after x_d is reachable again; DARAC
touches at least 3 times; every damped scheme ends below 0.05 mm with a joint-speed RMS over the last
second below 0.01 rad/s. The lines of 1 s and 4 s are run and reported.

circle-beyond-reach: a horizontal circle 66 mm beyond the reach sphere. HDRAC's projection error
|x - P(x_d)| stays <= 6 mm while x_d is out of reach after its first touch of the sphere and <= 10 mm
overall; it touches the sphere at most twice and stays within 3 mm of it; DARAC touches at least 3 times
and leaps at least 5 mm off it; RAC diverges (or the plant faults) within 0.1 s of x_d leaving the sphere.

Under --actuators real HDRAC runs both paths with no command clipped, every torque within its effort,
every joint speed within 1.01 x its limit, 0 joint-limit hits at the plant's stops and every joint within
its range. Every log of a damped scheme replays bit for bit, and the plots of the circle draw the desired path. The
figures are printed (the README's "Paths" quotes them)."""
import json
import os
import subprocess

from e2e import HDRAC, check, finish, launch, log_metrics, replay, workdir

d = workdir("paths")


def run(scenario, scheme, *flags, tag=""):
    log = f"{d}/{scenario}-{scheme}{tag}.lcmlog"
    rc = launch(f"{scenario}.yaml", log, "--scheme", scheme, *flags)
    m = log_metrics(log)
    p = m.get("path", {})
    keys = ("tracking_error_max_m", "tracking_error_rms_m", "projection_error_max_m", "projection_error_rms_m",
            "projection_error_out_of_reach_max_m", "projection_error_after_touch_max_m", "max_off_boundary_m",
            "first_touch_s", "recovery_1mm_s", "diverged_s", "out_of_reach_s", "sphere_touches")
    fig = {k: p.get(k) for k in keys}
    fig.update({k: m.get(k) for k in ("boundary_touches", "final_error_m", "joint_speed_rms_last_1s_rad_s")})
    print(f"{scenario} {scheme}{tag}: launch rc {rc}; " + json.dumps(fig, default=float))
    return rc, m, p, log


def replays(name, log):
    rc, out, text = replay(log)
    check(rc == 0 and out.get("bit_identical") and out.get("compared", 0) > 1000,
          f"{name}: the log replays bit for bit ({text.strip()[:160]})")


def damped_at_rest(name, m):
    check(m["final_error_m"] < 5e-5, f"{name}: ends below 0.05 mm ({m['final_error_m'] * 1e3:.4f} mm)")
    check(m["joint_speed_rms_last_1s_rad_s"] < 0.01,
          f"{name}: joint-speed RMS over the last second below 0.01 rad/s ({m['joint_speed_rms_last_1s_rad_s']:.3g})")


# --- path-through-hole ---------------------------------------------------------------------------------
S = "path-through-hole"
rc, m, p, log = run(S, "rac")
enter = (p.get("out_of_reach_s") or [None])[0]
check(enter is not None and abs(enter - 0.616) < 0.01, f"rac: x_d leaves the reachable set at 0.62 s ({enter})")
check(p.get("diverged_s") is not None and enter is not None and p["diverged_s"] - enter <= 0.1,
      f"rac: diverges or faults within 0.1 s of x_d leaving the reachable set (at {p.get('diverged_s')} s)")

for scheme in ("hdrac", "darac", "drrac"):
    rc, m, p, log = run(S, scheme)
    check(rc == 0, f"{S} {scheme}: launch exits 0")
    replays(f"{S} {scheme}", log)
    damped_at_rest(f"{S} {scheme}", m)
    if scheme == "hdrac":
        check(m["boundary_touches"] <= 2, f"hdrac: touches the cylinder at most twice ({m['boundary_touches']})")
        check(p["max_off_boundary_m"] is not None and p["max_off_boundary_m"] <= 3e-3,
              f"hdrac: within 3 mm of the cylinder while x_d is inside, after its first touch "
              f"({(p['max_off_boundary_m'] or 0) * 1e3:.3f} mm)")
        check(abs(p["tracking_error_max_m"] - 0.181) <= 0.05 * 0.181,
              f"hdrac: largest tracking error 181 mm +- 5 % ({p['tracking_error_max_m'] * 1e3:.1f} mm)")
        check(p["recovery_1mm_s"] is not None and p["recovery_1mm_s"] <= 1.0,
              f"hdrac: back within 1 mm at most 1 s after x_d is reachable again ({p['recovery_1mm_s']} s)")
    if scheme == "darac":
        check(m["boundary_touches"] >= 3, f"darac: touches the cylinder at least 3 times ({m['boundary_touches']})")

for T in (1, 4):  # reported, not judged
    run(S, "hdrac", "--set", f"trajectory.duration={T}", "--duration", str(T + 3), tag=f"-T{T}")

# --- circle-beyond-reach -------------------------------------------------------------------------------
S = "circle-beyond-reach"
rc, m, p, log = run(S, "rac")
enter = (p.get("out_of_reach_s") or [None])[0]
check(p.get("diverged_s") is not None and enter is not None and p["diverged_s"] - enter <= 0.1,
      f"rac: diverges or faults within 0.1 s of x_d leaving the reach sphere (at {p.get('diverged_s')} s, "
      f"x_d beyond it from {enter} s)")

rc, m, p, log = run(S, "hdrac")
check(rc == 0, f"{S} hdrac: launch exits 0")
replays(f"{S} hdrac", log)
check(p.get("out_of_reach_boundary") == "sphere", "x_d leaves the workspace through the reach sphere")
check(p["projection_error_after_touch_max_m"] is not None and p["projection_error_after_touch_max_m"] <= 6e-3,
      f"hdrac: projection error <= 6 mm while x_d is out of reach, after the first touch "
      f"({(p['projection_error_after_touch_max_m'] or 0) * 1e3:.3f} mm)")
check(p["projection_error_max_m"] <= 10e-3, f"hdrac: projection error <= 10 mm overall ({p['projection_error_max_m'] * 1e3:.3f} mm)")
check(p["sphere_touches"] <= 2, f"hdrac: touches the sphere at most twice ({p['sphere_touches']})")
check(p["max_off_boundary_m"] is not None and p["max_off_boundary_m"] <= 3e-3,
      f"hdrac: within 3 mm of the sphere while x_d is beyond it ({(p['max_off_boundary_m'] or 0) * 1e3:.3f} mm)")

rc, m, p, log = run(S, "darac")
check(rc == 0, f"{S} darac: launch exits 0")
replays(f"{S} darac", log)
check(p["sphere_touches"] >= 3, f"darac: touches the sphere at least 3 times ({p['sphere_touches']})")
check(p["max_off_boundary_m"] is not None and p["max_off_boundary_m"] >= 5e-3,
      f"darac: leaps at least 5 mm off the sphere ({(p['max_off_boundary_m'] or 0) * 1e3:.3f} mm)")
# within the PUMA's limits (--actuators real: the plant clips at the efforts, the limit-aware law): HDRAC on
# both paths, nothing clipped, every torque within its effort, every joint speed within 1.01 x its limit
for S in ("path-through-hole", "circle-beyond-reach"):
    rc, m, p, log = run(S, "hdrac", "--actuators", "real", tag="-real")
    check(rc == 0 and m["limits"] == "scale" and m["enforce_torque_limits"], f"{S} --actuators real: launch exits 0")
    replays(f"{S} hdrac --actuators real", log)
    check(m["commands_clipped"] == 0, f"{S} --actuators real: no command clipped ({m['commands_clipped']})")
    check(max(m["peak_torque_over_effort"]) <= 1.0,
          f"{S} --actuators real: every torque within its effort ({max(m['peak_torque_over_effort']):.4f})")
    check(max(m["peak_speed_over_velocity"]) <= 1.01,
          f"{S} --actuators real: every |qd_i| <= 1.01 x its limit ({max(m['peak_speed_over_velocity']):.4f})")
    check(m["enforce_position_limits"] and m["position_limits"] and m["joint_limit_hits"] == 0,
          f"{S} --actuators real: the plant's joint stops on, 0 joint-limit hits ({m['joint_limit_hits_per_joint']})")
    check(all(u is None or u <= 1.0 for u in m["position_range_used"]),
          f"{S} --actuators real: every joint within its range ({m['position_range_used_max']})")
    print(f"{S} --actuators real: scaled ticks {m.get('limit_scaled_ticks')}, peak |tau|/effort "
          f"{max(m['peak_torque_over_effort']):.4f}, peak |qd|/velocity {max(m['peak_speed_over_velocity']):.4f}")
S = "circle-beyond-reach"

# the plots draw the desired path beside the actual ones, and the tracking and projection errors
r = subprocess.run([HDRAC, "plot", f"{d}/{S}-hdrac.lcmlog", f"{d}/{S}-darac.lcmlog", "-o", f"{d}/plots"],
                   capture_output=True, text=True, timeout=300, env={**os.environ, "MPLBACKEND": "Agg"})
written = r.stdout.split()
check(r.returncode == 0 and f"{d}/plots/path.png" in written and f"{d}/plots/xy_path.png" in written,
      f"plot writes path.png and xy_path.png ({r.stdout.strip()} {r.stderr.strip()[-200:]})")
finish()
