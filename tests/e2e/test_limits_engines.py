"""--actuators real and the payload on both engines: the same scenario in lockstep with the plant on ODE and
on MuJoCo, the plant's counters (HDRAC_PLANT_STATUS), the metrics and the verdicts compared.

- example 1, the paper's law on clipping drives (--actuators real, controller.limits=ignore), 8 s: commands
  clipped and joint stops hit on both. The clipped, fast transient separates the engines (their states
  differ by up to 0.025 rad at 0.76 s, ODE's first-order error at up to 16 rad/s), so the clip flags may
  differ in a few periods; the stops hit, the first clipped period and the rest point at joint 1's limit are
  the same.
- example 2, HDRAC, ideal actuators and a 2 kg payload the controller's model lacks, 8 s: the payload moves
  the rest point from 79.4 to 137.1 mm off the target on both engines (the payload merged the same way).
- example 2, the limit-aware law and 0.5 kg: joint 5 hits its stop twice on both, nothing clipped.
- panda-unreachable, the limit-aware law and 1 kg (7 joints): the same counters and the same rest.
On each run: the plant's clipped count is its count of FLAG_TORQUE_CLIPPED states, every counter of the last
status but joint_separation (0 in MuJoCo's joint coordinates) is the same on both engines (except the clip
count of the first), the log replays bit for bit. A second MuJoCo run of the 0.5 kg scenario gives the same
bytes. Then the faults: the plant alone, with no controller, exits 3 after its resends on either engine with
the same one-line reason and a last state flagged FAULT; RAC on path-through-hole, whose controller stops
answering, faults the plant at the same state with the same counters on both; a payload beyond the schema's
range is refused in one line on both."""
import os
import signal
import subprocess
import time

import numpy as np

from e2e import BIN, ROOT, URL, check, finish, launch, log_metrics, payloads, replay, workdir
from hdrac import plant_status_t, joint_state_t  # (after e2e, which puts the generated types on the path)
from hdrac_tools import channels as CH, logread

d = workdir("limits_engines")
ENGINES = ("ode", "mujoco")
FLAG_TORQUE_CLIPPED, FLAG_FAULT = joint_state_t.FLAG_TORQUE_CLIPPED, joint_state_t.FLAG_FAULT
COUNTERS = [f for f in plant_status_t.__slots__ if f not in
            ("utime", "mode", "flags", "step_ns", "max_step_ns", "max_lateness_ns", "joint_separation")]

RUNS = {
    "ex1-baseline": ("example1.yaml", "--actuators", "real", "--set", "controller.limits=ignore", "--duration", "8"),
    "ex2-payload2": ("example2.yaml", "--set", "plant.mismatch.payload=2", "--duration", "8"),
    "ex2-real-payload05": ("example2.yaml", "--actuators", "real", "--set", "plant.mismatch.payload=0.5",
                           "--duration", "8"),
    "panda-real-payload1": ("panda-unreachable.yaml", "--actuators", "real", "--set", "plant.mismatch.payload=1"),
}
logs, m, last = {}, {}, {}
for name, (scenario, *flags) in RUNS.items():
    for e in ENGINES:
        log = logs[name, e] = f"{d}/{name}-{e}.lcmlog"
        check(launch(scenario, log, *flags, "--engine", e) == 0, f"{name} on {e}: launch exits 0")
        m[name, e] = x = log_metrics(log)
        raw = payloads(log, {CH.STATE, CH.PLANT_STATUS})
        states = [joint_state_t.decode(p) for p in raw[CH.STATE]]
        status = last[name, e] = plant_status_t.decode(raw[CH.PLANT_STATUS][-1])
        flagged = sum(1 for s in states if s.flags & FLAG_TORQUE_CLIPPED)
        print(f"{name} on {e}: final error {x['final_error_m'] * 1e3:.6f} mm, RMS last 1 s "
              f"{x['joint_speed_rms_last_1s_rad_s']:.3g} rad/s, clipped {status.clipped}, stop hits "
              f"{list(status.joint_limit_hits)}, limit-scaled ticks {x['limit_scaled_ticks']}, joint separation "
              f"{status.joint_separation:.3g} m")
        check(x["engine"] == e, f"{name} on {e}: the metrics name the engine")
        check(status.clipped == flagged == x["commands_clipped"],
              f"{name} on {e}: the plant's clipped count is its clipped states ({status.clipped}, {flagged}, "
              f"metrics {x['commands_clipped']})")
        check(status.limit_hits == sum(status.joint_limit_hits), f"{name} on {e}: limit_hits is the sum per joint")
        check(status.braking_periods == 0 and status.rejected == 0 and x["states_unanswered"] == 0,
              f"{name} on {e}: no braking, no rejection, every state answered")
        if e == "mujoco":
            check(status.joint_separation == 0, f"{name} on {e}: joint_separation 0 in joint coordinates")
        rc, out, text = replay(log)
        check(rc == 0 and out.get("bit_identical") and out.get("compared", 0) > 1000,
              f"{name} on {e}: the log replays bit for bit ({text.strip()[:160]})")


def same_counters(name, skip=()):
    o, j = last[name, "ode"], last[name, "mujoco"]
    diff = {f: (getattr(o, f), getattr(j, f)) for f in COUNTERS
            if f not in skip and np.any(np.asarray(getattr(o, f)) != np.asarray(getattr(j, f)))}
    check(not diff, f"{name}: every counter of the last plant status the same on both engines ({diff or 'all equal'})")


def final_error_diff(name):
    return abs(m[name, "ode"]["final_error_m"] - m[name, "mujoco"]["final_error_m"])


# example 1 on clipping drives: clipped commands and stop hits on both
name = "ex1-baseline"
same_counters(name, skip=("clipped",))
o, j = last[name, "ode"], last[name, "mujoco"]
check(o.clipped > 100 and j.clipped > 100, f"{name}: the plant clips the paper's law on both ({o.clipped}, {j.clipped})")
check(o.limit_hits > 0 and list(o.joint_limit_hits) == list(j.joint_limit_hits),
      f"{name}: the same stop hits per joint on both ({list(o.joint_limit_hits)}, {list(j.joint_limit_hits)})")
flags = {e: np.asarray(logread.read_log(logs[name, e], None).state["flags"]) & FLAG_TORQUE_CLIPPED for e in ENGINES}
apart = np.nonzero(flags["ode"] != flags["mujoco"])[0]
first = [int(np.argmax(flags[e] > 0)) for e in ENGINES]
# measured: 4 of 2668 periods (205, 253-255, in the transient where the states are up to 0.025 rad apart)
check(len(apart) <= 8 and first[0] == first[1],
      f"{name}: the clip flags differ in {len(apart)} of {len(flags['ode'])} periods ({apart.tolist()[:10]}; at most 8), "
      f"the first clipped period the same ({first})")
# measured 0.42 um apart, resting at joint 1's limit
check(final_error_diff(name) < 1e-6 and m[name, "ode"]["final_error_m"] > 0.06,
      f"{name}: both rest held at a limit, 62.75 mm off, within 1 um of each other ({final_error_diff(name):.3g} m)")

# the 2 kg payload, ideal actuators: the rest point moves, the same on both
name = "ex2-payload2"
same_counters(name)
err = [m[name, e]["final_error_m"] for e in ENGINES]
# measured: 137.135 mm on both, 6.0e-9 m apart; 79.389 mm without the payload
check(all(0.13 < x < 0.145 for x in err) and final_error_diff(name) < 2e-8,
      f"{name}: the payload moves HDRAC's rest from 79.4 to 137.1 mm off on both engines ({err}, "
      f"{final_error_diff(name):.3g} m apart, at most 2e-8)")
check(all(m[name, e]["joint_speed_rms_last_1s_rad_s"] < 0.01 for e in ENGINES), f"{name}: at rest on both")

# the limit-aware law with a payload: the stops, the law's scaling, nothing clipped
for name, hits, bound in (("ex2-real-payload05", 2, 3e-6), ("panda-real-payload1", 0, 3e-9)):
    same_counters(name)
    o = last[name, "ode"]
    # measured: 84.2540 / 84.2550 mm (9.4e-7 m apart) and 424.2645 mm on both (7.6e-10 m apart)
    check(o.clipped == 0 and o.limit_hits == hits and final_error_diff(name) < bound,
          f"{name}: nothing clipped, {hits} stop hits, the rest points {final_error_diff(name):.3g} m apart (at most "
          f"{bound:g})")

again = f"{d}/ex2-real-payload05-mujoco-again.lcmlog"
scenario, *flags = RUNS["ex2-real-payload05"]
check(launch(scenario, again, *flags, "--engine", "mujoco") == 0, "the 0.5 kg run on MuJoCo again: launch exits 0")
a, b = payloads(logs["ex2-real-payload05", "mujoco"], {CH.STATE, CH.PLANT_STATUS, CH.COMMAND}), \
    payloads(again, {CH.STATE, CH.PLANT_STATUS, CH.COMMAND})
for ch in (CH.STATE, CH.PLANT_STATUS, CH.COMMAND):
    check(len(a.get(ch, [])) == 2668 and a.get(ch) == b.get(ch),
          f"{ch}: two MuJoCo lockstep runs with the payload give the same bytes ({len(a.get(ch, []))} messages)")

# Faults: the plant alone, no controller: resends, then exit 3 with one line and a last FAULT state.
example2 = os.path.join(ROOT, "scenarios", "example2.yaml")
reasons = {}
for e in ENGINES:
    log = f"{d}/no-controller-{e}.lcmlog"
    if os.path.exists(log):
        os.remove(log)
    logger = subprocess.Popen([os.path.join(BIN, "hdrac-logger"), "--lcm-url", URL, log],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    time.sleep(0.5)  # subscribed before the plant's first state
    try:
        r = subprocess.run([os.path.join(BIN, "hdrac-plant"), "--config", example2, "--engine", e, "--lcm-url", URL,
                            "--set", "plant.lockstep_timeout=0.05", "--set", "plant.lockstep_resends=3",
                            "--set", "plant.mismatch.payload=1", "--duration", "1"],
                           capture_output=True, text=True, timeout=60)
    finally:
        logger.send_signal(signal.SIGINT)
        logger.wait(timeout=30)
    faults = [ln for ln in r.stderr.splitlines() if "fault" in ln]
    reasons[e] = faults
    states = [joint_state_t.decode(p) for p in payloads(log, {CH.STATE}).get(CH.STATE, [])]
    print(f"no controller, {e}: exit {r.returncode}: {faults}; {len(states)} states logged")
    check(r.returncode == 3 and len(faults) == 1 and "no valid command for state 0 after 3 resends" in faults[0],
          f"no controller, {e}: exit 3 with one fault line")
    check(len(states) == 5 and states[-1].flags & FLAG_FAULT and all(s.seq == 0 for s in states),
          f"no controller, {e}: state 0, its 3 resends and a last state flagged FAULT ({len(states)} states)")
check(reasons["ode"] == reasons["mujoco"], "no controller: the same reason on both engines")

# RAC on path-through-hole: the controller stops answering as x_d leaves the reachable set (state 208 on
# both, measured), and the plant faults after its 25 resends, on either engine with the same counters.
ends = {}
for e in ENGINES:
    log = f"{d}/rac-hole-{e}.lcmlog"
    rc = launch("path-through-hole.yaml", log, "--scheme", "rac", "--engine", e)
    raw = payloads(log, {CH.STATE, CH.PLANT_STATUS})
    st = plant_status_t.decode(raw[CH.PLANT_STATUS][-1])
    ends[e] = {f: getattr(st, f) for f in COUNTERS}
    last_state = joint_state_t.decode(raw[CH.STATE][-1])
    print(f"rac on path-through-hole, {e}: launch rc {rc}, last state seq {last_state.seq}, resends {st.resends}")
    check(rc != 0 and last_state.flags & FLAG_FAULT and st.resends == 25 and st.rejected == 0,
          f"rac on path-through-hole, {e}: the run fails with the plant's fault after 25 resends, nothing rejected")
check(ends["ode"] == ends["mujoco"] and ends["ode"]["seq"] > 100,
      f"rac on path-through-hole: the same last counters on both engines (faulted at state {ends['ode']['seq']})")
for e in ENGINES:
    r = subprocess.run([os.path.join(BIN, "hdrac-plant"), "--config", example2, "--engine", e,
                        "--set", "plant.mismatch.payload=1000", "--duration", "1"], capture_output=True, text=True,
                       timeout=60)
    lines = r.stderr.strip().splitlines()
    print(f"payload 1000 kg, {e}: exit {r.returncode}: {r.stderr.strip()}")
    check(r.returncode == 2 and len(lines) == 1 and "plant.mismatch.payload" in lines[0] and not r.stdout,
          f"payload 1000 kg, {e}: refused in one line, exit 2")
finish()
