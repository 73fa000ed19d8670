"""The bench's instructions section: the controller tick's cost in instructions executed, counted by
valgrind's callgrind, for hdrac's core tick and for its KDL peer (the same law on Orocos KDL's model
routines, bench/kdl_peer.hpp), on the PUMA 560 over the same 200 configurations as section tick. Run by
`tools/hdrac bench --only instructions [-o FILE]` and by `make bench`.

Instruction counts do not move with the host's load or clock, so the hdrac-versus-KDL ratio and a before/
after comparison of a change to the law are stable across runs and machines of the same build (compiler,
flags, Eigen): two runs of the same build give the same counts. Each case runs `hdrac-bench --count-ticks
SPEC N` under callgrind with collection switched on only inside the counted loop
(`--toggle-collect=hdrac_bench_counted_*`), so the set-up (model, samples, controller) is not counted.

The trajectory cases count the controller node's tick (`--count-ticks node:KIND`: the set-point, the law,
the command) with each kind of section tick's trajectory_tick, over the same made-up states (the motion's
first 1.8 s), against the node with the step target of the same task: the set-point's cost in instructions;
and waypoints_oriented_moving, the oriented waypoints started mid-turn (from_velocity, from_acceleration, as a
run-time replacement logs them), whose first segment times the rotation vector.

The limits cases count the core tick with controller.limits: scale (`hdrac:SCHEME:VARIANT:TASK:scale`) against
the same tick with ignore, for the schemes whose braking-distance bound needs the smallest singular triplet; and
the singular cases count that triplet alone (`singular:direct`, `singular:eigen`: singular.hpp's direct form,
with the eigen-solve where it refuses, against the eigen-solve alone) on the same configurations' tool Jacobians.
"""
import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CASES = [(scheme, variant, task)
         for task in ("position", "pose")
         for variant in ("dddlsm", "svd")
         for scheme in ("hdrac", "rac")]
TICKS = 2000
LIMITS_CASES = [(scheme, "dddlsm", task) for task in ("pose", "position") for scheme in ("hdrac", "drrac")]
# (kind, task) of section tick's trajectory_tick: bench/tick.cpp, kTrajectoryKinds
TRAJECTORY_CASES = [("line", "position"), ("waypoints", "position"), ("samples", "position"),
                    ("waypoints_oriented", "pose"), ("samples_oriented", "pose"),
                    ("waypoints_oriented_moving", "pose")]  # (and this one only here: started mid-turn)


def bench_binary():
    build = os.environ.get("HDRAC_BUILD_DIR", os.path.join(REPO, "build"))
    return os.path.join(build, "bin", "hdrac-bench")


def count(binary, spec, ticks, work):
    """Instructions executed by `ticks` ticks of one case (callgrind's Ir inside the counted loop)."""
    out = os.path.join(work, spec.replace(":", "-") + ".callgrind")
    r = subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}",
                        "--toggle-collect=hdrac_bench_counted_*", binary, "--count-ticks", spec, str(ticks)],
                       capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"callgrind on {spec} failed (exit {r.returncode}): {r.stderr.strip()[-400:]}")
    report = json.loads(r.stdout)
    if report["ticks"] != ticks:
        raise RuntimeError(f"{spec}: ran {report['ticks']} ticks, asked {ticks}")
    count.last_report = report
    with open(out) as f:
        m = re.search(r"^summary:\s*(\d+)", f.read(), re.M)
    if not m:
        raise RuntimeError(f"{spec}: no summary line in {out}")
    return int(m.group(1)), report["checksum"]


def main(argv=None):
    p = argparse.ArgumentParser(prog="hdrac bench --only instructions", description=__doc__.split("\n\n")[0])
    p.add_argument("-o", "--output", metavar="FILE", help="the JSON document (default: stdout)")
    p.add_argument("--ticks", type=int, default=TICKS, help=f"ticks per case (default {TICKS})")
    a = p.parse_args(argv)
    if a.ticks <= 0:
        p.error("--ticks: a positive number")
    if shutil.which("valgrind") is None:
        sys.exit("bench instructions: valgrind is not installed (Debian: apt-get install valgrind)")
    binary = bench_binary()
    if not os.access(binary, os.X_OK):
        sys.exit(f"bench instructions: {binary} is not built; run make build")
    t0 = time.monotonic()
    work = tempfile.mkdtemp(prefix="hdrac-bench-instr-")
    try:
        cases = []
        for scheme, variant, task in CASES:
            spec = f"{scheme}:{variant}:{task}"
            h, h_sum = count(binary, "hdrac:" + spec, a.ticks, work)
            k, k_sum = count(binary, "kdl:" + spec, a.ticks, work)
            case = {"scheme": scheme, "variant": variant, "task": task,
                    "hdrac_instructions_per_tick": round(h / a.ticks, 1),
                    "kdl_peer_instructions_per_tick": round(k / a.ticks, 1),
                    "ratio_hdrac_over_peer": round(h / k, 4),
                    "checksums": [h_sum, k_sum]}
            cases.append(case)
            print(f"instructions: {spec}: hdrac {h / a.ticks:.0f}, kdl peer {k / a.ticks:.0f} per tick, "
                  f"ratio {h / k:.3f}", file=sys.stderr)
        steps = {task: count(binary, f"node:step_{task}", a.ticks, work) for task in ("position", "pose")}
        trajectories = []
        for kind, task in TRAJECTORY_CASES:
            n, n_sum = count(binary, f"node:{kind}", a.ticks, work)
            s = steps[task][0]
            trajectories.append({"kind": kind, "task": task,
                                 "node_instructions_per_tick": round(n / a.ticks, 1),
                                 "step_target_instructions_per_tick": round(s / a.ticks, 1),
                                 "delta_per_tick": round((n - s) / a.ticks, 1),
                                 "checksums": [n_sum, steps[task][1]]})
            print(f"instructions: node {kind} ({task}): {n / a.ticks:.0f} per tick, step target {s / a.ticks:.0f}, "
                  f"delta {(n - s) / a.ticks:+.0f}", file=sys.stderr)
        limits_cases = []
        for scheme, variant, task in LIMITS_CASES:
            spec = f"hdrac:{scheme}:{variant}:{task}"
            i, i_sum = count(binary, spec, a.ticks, work)
            sc, sc_sum = count(binary, spec + ":scale", a.ticks, work)
            fallbacks = count.last_report.get("direction_fallbacks", 0)
            limits_cases.append({"scheme": scheme, "variant": variant, "task": task,
                                 "ignore_instructions_per_tick": round(i / a.ticks, 1),
                                 "scale_instructions_per_tick": round(sc / a.ticks, 1),
                                 "direction_fallbacks": fallbacks, "checksums": [i_sum, sc_sum]})
            print(f"instructions: {spec}: ignore {i / a.ticks:.0f}, scale {sc / a.ticks:.0f} per tick "
                  f"({fallbacks} of the configurations from the eigen-solve)", file=sys.stderr)
        d, d_sum = count(binary, "singular:direct", a.ticks, work)
        refused = count.last_report["direct_refused"]
        e, e_sum = count(binary, "singular:eigen", a.ticks, work)
        singular = {"direct_instructions_per_call": round(d / a.ticks, 1),
                    "eigen_instructions_per_call": round(e / a.ticks, 1), "ratio_direct_over_eigen": round(d / e, 4),
                    "direct_refused": refused, "checksums": [d_sum, e_sum]}
        print(f"instructions: smallest singular triplet 6x6: direct {d / a.ticks:.0f}, eigen-solve {e / a.ticks:.0f} "
              f"per call, ratio {d / e:.3f} ({refused} refused)", file=sys.stderr)
        vg = subprocess.run(["valgrind", "--version"], capture_output=True, text=True).stdout.strip()
        doc = {"instructions": {
            "what": "instructions executed per controller tick (valgrind --tool=callgrind, Ir inside the counted "
                    "loop only), hdrac's core tick against its KDL peer, PUMA 560, 200 configurations",
            "tool": vg, "ticks_per_case": a.ticks, "cases": cases,
            "trajectory_cases_what": "instructions per ControllerNode::tick (command only), hdrac dddlsm, with each "
                                     "kind of trajectory_tick's trajectory against the step target of its task",
            "trajectory_cases": trajectories,
            "limits_cases_what": "instructions per core tick with controller.limits: scale against ignore, dddlsm, "
                                 "HDRAC and DRRAC (the schemes with the braking-distance bound)",
            "limits_cases": limits_cases,
            "singular_what": "instructions per call of the pose task's smallest singular triplet (singular.hpp) on "
                             "the 200 configurations' tool Jacobians: direct form (eigen-solve where it refuses) "
                             "against the eigen-solve alone",
            "singular": singular,
            "wall_seconds": round(time.monotonic() - t0, 1)}}
        text = json.dumps(doc, indent=2)
        if a.output:
            os.makedirs(os.path.dirname(os.path.abspath(a.output)), exist_ok=True)
            with open(a.output, "w") as f:
                f.write(text + "\n")
        else:
            print(text)
        return 0
    except RuntimeError as e:
        sys.exit(f"bench instructions: {e}")
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
