"""Example 2 within the PUMA's limits, lockstep, 8 s, through both daemons: the plant clips every command
beyond the URDF's effort (--actuators real). The limit-aware law (controller.limits: scale) must keep the
paper's promise there: HDRAC comes to rest on the boundary point nearest the target, nothing clipped, every
joint speed within its limit; DARAC, under the same limits, still oscillates. The baseline (the paper's law on
the same clipping drives) is run too and must be seen failing, or the test would not show what the limits do.
Every log replays bit for bit."""
import math

from e2e import check, finish, launch, log_metrics, replay, workdir

d = workdir("real_actuators")
R = 0.2435 - 0.0934  # the N = 0 circle, d2 - d3
IDEAL_ERROR = R - math.hypot(0.05, 0.05)  # the boundary point nearest the target: 79.39 mm from it

runs = {"hdrac": ("--scheme", "hdrac"), "darac": ("--scheme", "darac"),
        "baseline": ("--scheme", "hdrac", "--set", "controller.limits=ignore")}
m = {}
for name, flags in runs.items():
    log = f"{d}/example2-{name}-real.lcmlog"
    check(launch("example2.yaml", log, "--actuators", "real", "--duration", "8", *flags) == 0,
          f"{name}: launch --actuators real exits 0")
    m[name] = log_metrics(log)
    rc, out, text = replay(log)
    check(rc == 0 and out.get("compared", 0) > 2600, f"{name}: the log replays bit for bit ({text.strip()[:120]})")
    x = m[name]
    print(f"{name}: limits {x['limits']}, final error {x['final_error_m'] * 1e3:.4f} mm, "
          f"to the boundary point {x['final_distance_to_nearest_boundary_point_m'] * 1e3:.4f} mm, RMS last 1 s "
          f"{x['joint_speed_rms_last_1s_rad_s']:.3g} rad/s, clipped {x['commands_clipped']}, peak |tau|/effort "
          f"{max(x['peak_torque_over_effort']):.6f}, peak |qd|/velocity {max(x['peak_speed_over_velocity']):.6f}, "
          f"touches {x['boundary_touches']}")

h, a, b = m["hdrac"], m["darac"], m["baseline"]
check(h["limits"] == "scale" and h["enforce_torque_limits"], "--actuators real: limit-aware law, enforcing plant")
check(abs(h["final_error_m"] - IDEAL_ERROR) < 5e-4,
      f"HDRAC: final error within 0.5 mm of the ideal run's {IDEAL_ERROR * 1e3:.2f} mm")
check(h["final_distance_to_nearest_boundary_point_m"] < 5e-4, "HDRAC ends at the boundary point nearest the target")
check(h["joint_speed_rms_last_1s_rad_s"] < 0.01, "HDRAC comes to rest: joint-speed RMS over the last second < 0.01 rad/s")
check(h["commands_clipped"] == 0 and h["plant_flags"]["torque_clipped"] == 0, "HDRAC: the plant clips no command")
check(max(h["peak_torque_over_effort"]) <= 1.0, "HDRAC: no command beyond an effort")
check(max(h["peak_speed_over_velocity"]) <= 1.01, "HDRAC: every logged |qd_i| at most 1.01 x its velocity limit")
check(h["limit_scaled_ticks"] > 0, "HDRAC: the law did scale (the limits bind in this scenario)")
check(a["joint_speed_rms_last_1s_rad_s"] > 1.0, "DARAC under the same limits still oscillates (RMS > 1 rad/s)")
check(a["commands_clipped"] == 0, "DARAC: the plant clips no command")
# the paper's law on clipping drives: the plant clips, and HDRAC's promise is lost
check(b["limits"] == "ignore" and b["commands_clipped"] > 100, "baseline: the plant clips the paper's law")
check(b["joint_speed_rms_last_1s_rad_s"] > 0.1 or abs(b["final_error_m"] - IDEAL_ERROR) > 5e-4,
      "baseline: HDRAC does not come to rest on the boundary point")
check(b["rejected_by"].get("plant", 0) == 0, "baseline: clipped, never rejected (a real drive saturates)")
finish()
