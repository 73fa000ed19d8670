"""Joint position limits, lockstep through both daemons: example-robot-data's z1 (6 joints, tool link06,
pose task, svd, rho2, 3 ms), from a start of the sweep (seed 1, start 0) to a target beyond reach, the
start's orientation held.

- --actuators ideal (no stops, no bound): joints leave their URDF range (the figures are printed).
- --actuators real with the plant's stops but without the controller's bound: the plant holds the joints at
  their stops and counts the hits.
- --actuators real (stops and bound): 0 hits, every joint within its range, no command clipped, HDRAC comes
  to rest (joint-speed RMS over the last second below 0.01 rad/s), and the log replays bit for bit.

Needs example-robot-data (scripts/bootstrap.sh --sweep-venv, which scripts/test.sh runs); without it the test
fails and says how to install it."""
import json
import os
import sys

from e2e import check, finish, launch, log_metrics, replay, workdir

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))), "tools"))
from hdrac_tools import sweep  # noqa: E402

erd = sweep.example_robot_data_dir()
if erd is None:
    print("FAIL: example-robot-data is not installed: run scripts/bootstrap.sh --sweep-venv")
    sys.exit(1)
d = workdir("joint_limits")
scenario = os.path.join(d, "z1-beyond.yaml")
with open(scenario, "w") as f:
    json.dump({
        "name": "z1-beyond", "description": "z1, a target beyond reach", "duration": 5.0,
        "robot": {"urdf": os.path.join(erd, "z1_description", "urdf", "z1.urdf"), "tool_link": "link06"},
        "controller": {"scheme": "hdrac", "variant": "svd", "task": "pose", "damping": "rho2", "period": 0.003,
                       "kp": 64, "kd": 16, "delta": 0.02},
        "plant": {"physics_step": 0.00025},
        "initial": {"joints": [1.2566925958705104, 2.377002629079421, -0.6685411318991501, -0.4468063588379516,
                               0.3723193123043653, 1.2157183851396152]},
        "target": {"position": [-0.847980750528533, 0.29123254610599825, 0.3491502208575553],
                   "orientation": [0.5990350029183209, 0.10930410125557333, 0.7730611379832978,
                                   0.17772494385236842],
                   "use_orientation": True},
    }, f)


def run(tag, *flags):
    log = f"{d}/z1-{tag}.lcmlog"
    rc = launch(scenario, log, *flags)
    m = log_metrics(log)
    fig = {k: m.get(k) for k in ("joint_limit_hits", "joint_limit_hits_per_joint", "position_range_used",
                                 "position_range_used_max", "commands_clipped", "final_error_m",
                                 "joint_speed_rms_last_1s_rad_s", "final_joints_rad")}
    print(f"z1 {tag}: launch rc {rc}; " + json.dumps(fig))
    check(rc == 0, f"z1 {tag}: launch exits 0")
    return m, log


m, _ = run("ideal", "--actuators", "ideal")
used = m["position_range_used"]
out = [(i + 1, u) for i, u in enumerate(used) if u is not None and u > 1.0]
check(bool(out), f"ideal: a joint leaves its range (joint, fraction of its half-range: {out})")
check(m["joint_limit_hits"] == 0 and not m["enforce_position_limits"], "ideal: no stops, no hits")

m, _ = run("stops-only", "--actuators", "real", "--set", "controller.position_limits=false")
check(m["enforce_position_limits"] and not m["position_limits"], "stops only: the plant's stops, not the bound")
check(m["joint_limit_hits"] > 0, f"stops only: the plant holds joints at their stops ({m['joint_limit_hits']} hits, "
      f"per joint {m['joint_limit_hits_per_joint']})")
check(max(u for u in m["position_range_used"] if u is not None) <= 1.0 + 1e-9,
      f"stops only: no joint beyond its stop ({m['position_range_used_max']})")

m, log = run("real", "--actuators", "real")
check(m["enforce_position_limits"] and m["position_limits"] and m["limits"] == "scale",
      "--actuators real: the stops, the bound and the limit-aware law")
check(m["joint_limit_hits"] == 0, f"real: 0 joint-limit hits ({m['joint_limit_hits_per_joint']})")
check(all(u is None or u < 1.0 for u in m["position_range_used"]),
      f"real: every joint within its range ({m['position_range_used_max']})")
check(m["commands_clipped"] == 0, f"real: no command clipped ({m['commands_clipped']})")
check(m["joint_speed_rms_last_1s_rad_s"] < 0.01,
      f"real: HDRAC comes to rest (joint-speed RMS over the last second {m['joint_speed_rms_last_1s_rad_s']:.3g} rad/s)")
rc, rep, text = replay(log)
check(rc == 0 and rep.get("bit_identical") and rep.get("compared", 0) > 1000,
      f"real: the log replays bit for bit ({text.strip()[:160]})")
finish()
