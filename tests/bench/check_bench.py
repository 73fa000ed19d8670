#!/usr/bin/env python3
"""ctest bench.quick: runs `hdrac-bench --quick` and checks its report. Asserts that the JSON is one
well-formed document, that every section is there and ran (ok: true), and that every heap-allocation count
of a control loop is exactly 0: the core tick, hdrac-controller's steady-state loop (lockstep round trips,
the lockstep run of example 2, the real-time runs) and hdrac-plant's lockstep loop. Timings are reported,
never asserted: speed goals live in the benchmark, not in timed unit tests."""
import json
import os
import subprocess
import sys
import tempfile


def main():
    if len(sys.argv) != 2:
        print("usage: check_bench.py PATH/TO/hdrac-bench", file=sys.stderr)
        return 2
    bench = sys.argv[1]
    failures = []
    with tempfile.TemporaryDirectory(prefix="hdrac-bench-test.") as tmp:
        out = os.path.join(tmp, "bench.json")
        r = subprocess.run([bench, "--quick", "-o", out], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                           text=True, timeout=240)
        sys.stderr.write(r.stderr)
        if r.returncode != 0:
            print(f"FAIL: hdrac-bench --quick exited {r.returncode}")
            return 1
        with open(out) as f:
            text = f.read()
    try:
        d = json.loads(text)
    except json.JSONDecodeError as e:
        print(f"FAIL: the report is not valid JSON: {e}")
        return 1
    if not isinstance(d, dict):
        print("FAIL: the report is not one JSON object")
        return 1

    def need(cond, what):
        if not cond:
            failures.append(what)
        return cond

    machine = d.get("machine", {})
    need(machine.get("cpu_model") and machine.get("kernel") and machine.get("online_cpus"),
         "machine: cpu_model, kernel and online_cpus")
    for s in ("controller_tick", "round_trip", "lockstep", "jitter", "scaling"):
        sec = d.get(s)
        if need(isinstance(sec, dict), f"section {s} present"):
            need(sec.get("ok") is True, f"section {s} ran (ok: true){': ' + sec.get('error', '') if sec.get('error') else ''}")

    def get(path):
        node = d
        for key in path:
            if isinstance(node, dict) and key in node:
                node = node[key]
            elif isinstance(node, list) and isinstance(key, int) and key < len(node):
                node = node[key]
            else:
                return None
        return node

    tick = d.get("controller_tick") or {}
    cases = tick.get("cases") or []
    need(len(cases) == 24, f"controller_tick: 24 cases (4 schemes x 3 forms x 2 tasks), got {len(cases)}")
    for c in cases:
        for side in ("hdrac", "kdl_peer"):
            need(all(k in (c.get(side) or {}) for k in ("p50_us", "p99_us", "max_us")),
                 f"controller_tick {c.get('scheme')}/{c.get('variant')}/{c.get('task')}: {side} p50/p99/max")
        need("ratio_hdrac_over_peer" in c, "controller_tick: ratio per case")
    arm = tick.get("arm_7dof") or {}
    need(len(arm.get("cases") or []) == 16, "controller_tick.arm_7dof: 16 cases (4 schemes x 2 forms x 2 tasks)")
    need(all("ratio_hdrac_over_peer" in c for c in arm.get("cases") or []), "controller_tick.arm_7dof: ratio per case")
    need((arm.get("max_rel_torque_diff_vs_peer") or 1.0) < 1e-9, "controller_tick.arm_7dof: torques agree with KDL's")
    traj = tick.get("trajectory_tick") or {}
    kinds = {c.get("kind"): c for c in traj.get("cases") or []}
    need(sorted(kinds) == ["line", "samples", "samples_oriented", "waypoints", "waypoints_oriented"],
         f"controller_tick.trajectory_tick: line, samples, samples_oriented, waypoints, waypoints_oriented, got {sorted(kinds)}")
    need(all(all(k in c for k in ("step_target", "trajectory", "delta_p50_us", "ratio_p50")) for c in kinds.values()),
         "controller_tick.trajectory_tick: per kind the step target, the trajectory, delta and ratio of p50")
    need(traj.get("allocations_in_node_ticks") == 0, "controller_tick.trajectory_tick: no allocation in a node tick")

    pairs = get(("scaling", "pairs")) or []
    need([p.get("n") for p in pairs] == [1, 2, 4, 8], "scaling: N = 1, 2, 4, 8")
    for p in pairs:
        # how many ticks each pair reports is a timing figure (on two cores eight pairs may starve some): not asserted
        need(len(p.get("per_pair") or []) == p.get("n") and all("ticks_reported" in q for q in p["per_pair"]),
             f"scaling N = {p.get('n')}: a row per pair")
        need("missed_periods_total" in p and "cyclictest_beside" in p, f"scaling N = {p.get('n')}: missed periods, cyclictest")

    zero = [
        (("controller_tick", "allocations", "hdrac_core_tick"), "core tick"),
        (("controller_tick", "arm_7dof", "allocations_in_hdrac_ticks"), "7-joint core tick"),
        (("round_trip", "controller_steady_state_allocations", "main_thread"), "hdrac-controller lockstep round trips"),
        (("lockstep", "memory", "steady_state_allocations", "hdrac_controller", "main_thread"),
         "hdrac-controller lockstep loop (example 2)"),
        (("lockstep", "memory", "steady_state_allocations", "hdrac_plant", "main_thread"),
         "hdrac-plant lockstep loop (example 2)"),
        (("jitter", "rates", 0, "controller_loop_allocations", "main_thread"), "hdrac-controller real-time loop, 1 kHz"),
        (("jitter", "rates", 1, "controller_loop_allocations", "main_thread"), "hdrac-controller real-time loop, 4 kHz"),
    ]
    for path, what in zero:
        v = get(path)
        if need(isinstance(v, int), f"allocation count of the {what} reported ({'.'.join(map(str, path))})"):
            need(v == 0, f"heap allocations in the {what}: {v}, must be 0")

    need(isinstance(get(("round_trip", "ratio_controller_over_raw", "p50")), (int, float)), "round_trip ratio")
    need(isinstance(get(("round_trip", "ratio_controller_over_bare_udp", "p50")), (int, float)),
         "round_trip ratio against the bare UDP ping-pong")
    need(isinstance(get(("lockstep", "speed", "sim_s_per_wall_s")), (int, float)), "lockstep speed")
    need(isinstance(get(("lockstep", "replay", "hdrac_replay_states_per_s")), (int, float)), "replay throughput")

    if failures:
        for f in failures:
            print("FAIL: " + f)
        return 1
    print("bench report OK: every section present and ran; every allocation count 0")
    return 0


if __name__ == "__main__":
    sys.exit(main())
