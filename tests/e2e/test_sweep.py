"""A small fixed-seed `tools/hdrac sweep` through the daemons in lockstep, on the two arms robot/ ships besides
the PUMA (robot/ur5.urdf, robot/panda.urdf), one start each, a reachable and a beyond-reach target, HDRAC and
DARAC, ideal and real actuators; plus a 5-joint copy of the UR5 the loader must refuse. It needs no download.

What it asserts, with numbers:
- the arm it cannot load is listed with the loader's one-line reason, naming the file and the joint count;
- the oracle: V's gradient -J^T eps equals central differences of V (to 1e-6) at random configurations; its
  global minimum is stationary (projected gradient below the sweep's tolerance) and no higher than the V of
  any run's final state; the start of a beyond-reach case is far from stationary (> 100 x the tolerance),
  so the stationarity test can fail;
- every verdict agrees with figures recomputed here from the run's own log (errors below 1e-6 from 3 s on,
  joint-speed RMS over the last second, commands clipped, faults);
- the outcomes of this seed: with ideal actuators HDRAC converges to both reachable targets below 1e-6 m and
  1e-6 rad within 3 s; with real actuators HDRAC comes to rest beyond the UR5's reach at a stationary point
  that is a local minimum (its tool point over 10 mm farther from the target than the oracle's global
  minimum), no command clipped; DARAC is not at rest beyond reach with ideal actuators on either arm, nor
  with real ones on the UR5, and those runs fail with that reason; a run that faulted fails with a fault
  reason;
- the logs of the runs that did not fault replay bit for bit, as the sweep reports.
Usage: test_sweep.py"""
import json
import os
import re
import subprocess
import sys
import urllib.parse

import numpy as np

from e2e import BIN, HDRAC, ROOT, URL, check, finish, workdir
from hdrac_tools import logread, sweep as S

SEED = 4
d = workdir("sweep")
out = os.path.join(d, "out")

# a 5-joint copy of the UR5: its last revolute joint made fixed
ur5 = open(os.path.join(ROOT, "robot", "ur5.urdf")).read()
names = re.findall(r'<joint name="([^"]+)" type="revolute"', ur5)
five = re.sub(rf'(<joint name="{re.escape(names[-1])}" type=)"revolute"', r'\1"fixed"', ur5)
five_path = os.path.join(d, "ur5_five.urdf")
with open(five_path, "w") as f:
    f.write(five)

port = urllib.parse.urlsplit(URL).netloc.rsplit(":", 1)[1]
cmd = [HDRAC, "sweep", "--arms", "robot-ur5,robot-panda", "--urdf", five_path, "--starts", "1", "--seed", str(SEED),
       "--targets", "reachable,beyond", "--schemes", "hdrac,darac", "--actuators", "ideal,real", "--jobs", "1",
       "--port", port, "-o", out]
r = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
print(r.stdout[-3000:], r.stderr[-2000:], sep="\n")
check(r.returncode == 0, f"sweep exits 0 ({r.returncode})")
summary = json.load(open(os.path.join(out, "summary.json")))
check(summary["runs"] == 16, f"16 runs: 2 arms x 2 targets x 2 schemes x 2 actuator modes ({summary['runs']})")
refused = {x["arm"]: x["reason"] for x in summary["refused"]}
reason = refused.get("ur5_five", "")
check(five_path in reason and "5 revolute joints" in reason and "\n" not in reason,
      f"the 5-joint arm is listed as not loaded with the loader's one-line reason ({reason!r})")

runs = []
for arm_name in ("robot-ur5", "robot-panda"):
    doc = json.load(open(os.path.join(out, f"{arm_name}.json")))
    check(os.path.isfile(os.path.join(out, f"{arm_name}.md")), f"{arm_name}: a markdown table")
    arm = S.Arm(arm_name, os.path.join(ROOT, "robot", arm_name[len("robot-"):] + ".urdf"), "tool")
    q0, targets = S.make_cases(arm, SEED, 0, doc["reach_m"])
    beyond = targets["beyond"]
    p_t, R_t = beyond["position"], beyond["rotation"]

    rng = np.random.default_rng(11)
    worst = 0.0
    for _ in range(5):
        q = arm.random_q(rng)
        _, g = arm.value_grad(q, p_t, R_t)
        fd = np.array([(arm.error(q + 1e-6 * e, p_t, R_t)[1] - arm.error(q - 1e-6 * e, p_t, R_t)[1]) / 2e-6
                       for e in np.eye(arm.n)])
        worst = max(worst, float(np.abs(g - fd).max()))
    check(worst < 1e-6, f"{arm_name}: -J^T eps is V's gradient (max difference to central differences {worst:.2e})")

    orc = doc["oracles"]["0"]
    g_min = float(np.abs(arm.projected_gradient(np.array(orc["q_min"]), p_t, R_t)).max())
    check(g_min < S.STATIONARY_TOL, f"{arm_name}: the oracle's minimum is stationary (|J^T eps| {g_min:.2e})")
    g0 = float(np.abs(arm.projected_gradient(q0, p_t, R_t)).max())
    check(g0 > 100 * S.STATIONARY_TOL, f"{arm_name}: the beyond-reach start is not stationary (|J^T eps| {g0:.3g})")
    check(orc["position_error_min_m"] > 0.05, f"{arm_name}: the beyond target is out of reach "
          f"(best position error {orc['position_error_min_m']:.4f} m)")

    for run in doc["runs"]:
        runs.append(run)
        tag = f"{arm_name} {run['target']} {run['scheme']} {run['actuators']}"
        log = logread.read_log(run["log"], None)
        t = log.status_time()
        ss = log.status
        late = t >= S.CONVERGED_BY_S
        conv = bool(t[-1] >= S.DURATION_S - 0.01 and np.all(ss["position_error"][late] < 1e-6)
                    and np.all(ss["orientation_error"][late] < 1e-6))
        st_t = log.state_time()
        keep = st_t <= S.DURATION_S + 1e-12
        qd = log.state["velocity"][keep & (st_t > st_t[keep][-1] - 1.0)]
        rms = float(np.sqrt(np.mean(np.sum(qd ** 2, axis=1))))
        clipped = run["commands_clipped"] if run["actuators"] == "real" else 0
        faults = int(np.bitwise_or.reduce(ss["faults"]))
        faulted = faults != 0 or run["launch_rc"] != 0 or run["states_unanswered"] != 0
        check(faulted == any(x.startswith("fault") for x in run["reasons"]),
              f"{tag}: a fault reason exactly when the run faulted (mask {faults}, exit {run['launch_rc']})")
        if run["target"] == "reachable":
            expect = conv and clipped == 0 and not faulted
        else:
            _, v = arm.error(np.array(run["final_joints"]), p_t, R_t)
            check(orc["V_min"] <= v + 1e-12, f"{tag}: the global minimum V {orc['V_min']:.6g} <= the run's "
                  f"final V {v:.6g} (gap {run['gap_position_m'] * 1e3:.3f} mm)")
            expect = rms < 0.01 and run["stationarity"] < S.STATIONARY_TOL and clipped == 0 and not faulted
        check(abs(rms - run["rms_last_1s_rad_s"]) <= 1e-9 * max(1.0, rms),
              f"{tag}: joint-speed RMS over the last second {rms:.3g} rad/s, as the sweep says")
        check(run["verdict"] == expect, f"{tag}: verdict {run['verdict']} agrees with the log's figures "
              f"(converged from 3 s {conv}, RMS {rms:.3g}, clipped {clipped}, faults {faults}; {run['reasons']})")
        print(f"{tag}: final {run['final_position_error_m']:.3g} m / {run['final_orientation_error_rad']:.3g} rad, "
              f"RMS {rms:.3g} rad/s, |J^T eps| {run.get('stationarity', float('nan')):.3g}, "
              f"verdict {run['verdict']}")

        if not faulted:
            r = subprocess.run([os.path.join(BIN, "hdrac-replay"), run["log"], "--channel-prefix",
                                run["channel_prefix"], "--json"], capture_output=True, text=True, timeout=300)
            rc, text = r.returncode, r.stdout + r.stderr
            rep = json.loads(r.stdout) if r.stdout.strip().startswith("{") else {}
            check(rc == 0 and rep.get("bit_identical"), f"{tag}: the log replays bit for bit ({text.strip()[:160]})")
            check(run["replay_bit_identical"] is True, f"{tag}: the sweep reports the replay bit-identical too")
        if run["scheme"] == "hdrac" and run["actuators"] == "ideal" and run["target"] == "reachable":
            check(run["verdict"], f"{tag}: hdrac converges below 1e-6 m and 1e-6 rad within 3 s "
                  f"(at {run['converged_at_s']} s; {run['reasons']})")
        if run["scheme"] == "hdrac" and run["actuators"] == "real" and run["target"] == "beyond" and arm_name == "robot-ur5":
            check(run["verdict"] and run["gap_position_m"] > 0.01,
                  f"{tag}: hdrac rests at a stationary point (|J^T eps| {run['stationarity']:.2e}), a local minimum "
                  f"{run['gap_position_m'] * 1e3:.1f} mm worse than the global one ({run['reasons']})")
        # DARAC beyond reach: never at rest with ideal actuators; with real ones on the UR5 neither (on the Panda
        # the joints held at their limits, their share of the parts re-solved by the others, let it rest)
        if (run["scheme"] == "darac" and run["target"] == "beyond"
                and (run["actuators"] == "ideal" or arm_name == "robot-ur5")):
            check(not run["verdict"] and any(x.startswith("not at rest") for x in run["reasons"]),
                  f"{tag}: darac is not at rest beyond reach (RMS {rms:.3g} rad/s), and the run fails so")
finish()
