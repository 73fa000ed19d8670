"""`hdrac sweep`: a property-based sweep over arms, starts and targets, through the real daemons in lockstep,
with an optimality oracle for the targets beyond reach.

Per arm, N seeded starts (uniform within the URDF's position limits, kept LIMIT_MARGIN_RAD inside them,
accepted when the tool Jacobian's sigma_min / sigma_max > START_CONDITION); per start three targets, the
tool orientation held in each:
  reachable   the tool pose of a random configuration within the limits;
  beyond      the start's orientation, the position 1.2 to 2 x the reach from joint 1's origin in a random
              direction above it (reach: the largest distance from joint 1's origin to the tool point over
              REACH_SAMPLES random configurations);
  singular    the tool pose of a configuration with sigma_min / sigma_max < SINGULAR_CONDITION (found by
              minimising that ratio from a random configuration).
Each (start, target) runs with every scheme and actuator mode asked for (default hdrac and darac, ideal and
real): `tools/hdrac launch` on a generated scenario (pose task, svd variant, rho2, Kp 64, Kd 16, 3 ms,
controller.arrival_rate on unless --paper-rate; with real actuators controller.position_resolve on unless
--no-position-resolve), at most --jobs at a time, each on its own LCM port and channel prefix.

The oracle, for a beyond-reach target: V(q) = 1/2 |e_p|^2 + (1 - cos theta) over the joints within their
limits, e_p the tool's position error, theta the angle of R_target R^T. Its gradient is -J^T eps with
eps = [e_p; 1/2 vee(R_t R^T - R R_t^T)] (the orientation part is sin(theta) times the axis), J the model
library's tool Jacobian. The global minimum is the smallest V that L-BFGS-B reaches from ORACLE_STARTS
random starts plus the run's start. A run's final q is a stationary point when the projected gradient (a
component at a joint limit, within AT_LIMIT_RAD of it, dropped when it pushes outward) has max norm below STATIONARY_TOL.

Verdict per run (all must hold):
  converged   reachable and singular targets: position error < 1e-6 m and orientation error < 1e-6 rad
              from some time <= 3 s to the end;
  at rest     beyond reach: joint-speed RMS over the last second < 0.01 rad/s, and a stationary point;
  no fault    the launch exits 0, no controller fault bit in any status, every state answered;
  no clip     real actuators: 0 commands clipped by the plant.
Each log is also replayed (hdrac-replay) and whether every command was recomputed bit for bit is reported
beside the verdict.
"""
import argparse
import concurrent.futures
import glob
import json
import math
import os
import queue
import subprocess
import sys
import time
import zlib

import numpy as np

from . import schema
from .paths import REPO_ROOT, ToolError, build_program

SWEEP_VENV = os.path.join(REPO_ROOT, ".venv-sweep")
# example-robot-data 6.0.0's 6- and 7-joint arms: name, URDF under robots/, tool link.
EXAMPLE_ROBOT_DATA_ARMS = (
    ("ur3", "ur_description/urdf/ur3_robot.urdf", "tool0"),
    ("ur5", "ur_description/urdf/ur5_robot.urdf", "tool0"),
    ("ur10", "ur_description/urdf/ur10_robot.urdf", "tool0"),
    ("panda", "panda_description/urdf/panda.urdf", "panda_hand_tcp"),
    ("xarm7", "xarm_description/urdf/xarm7.urdf", "link_eef"),
    ("z1", "z1_description/urdf/z1.urdf", "link06"),
    ("kinova", "kinova_description/robots/kinova.urdf", "j2s6s200_end_effector"),
    ("talos_left_arm", "talos_data/robots/talos_left_arm.urdf", "wrist_left_ft_tool_link"),
    ("so100", "so_arm_description/urdf/so100.urdf", "gripper"),
    ("ur3_empty", "ur_description/urdf/ur3.urdf", "tool0"),
)
SCHEMES = ("hdrac", "darac")     # the default; any scheme of the schema may be asked for
ACTUATORS = ("ideal", "real")
TARGETS = ("reachable", "beyond", "singular")

LIMIT_MARGIN_RAD = 0.1
UNLIMITED_SPAN_RAD = math.pi          # a continuous joint (or one of +-2 pi) is sampled in [-pi, pi]
START_CONDITION = 0.05
SINGULAR_CONDITION = 1e-3
REACH_SAMPLES = 3000
BEYOND_FACTOR = (1.2, 2.0)
ORACLE_STARTS = 40
STATIONARY_TOL = 1e-4
CONVERGED_M, CONVERGED_RAD, CONVERGED_BY_S = 1e-6, 1e-6, 3.0
REST_RMS_RAD_S = 0.01
DURATION_S = 5.0
CONTROLLER = {"variant": "svd", "task": "pose", "damping": "rho2", "period": 0.003, "kp": 64, "kd": 16,
              "delta": 0.02, "arrival_rate": True}
AT_LIMIT_RAD = 5e-3   # a joint this close to a limit is at it (the controller's position bound keeps 1e-3 inside)
PHYSICS_STEP_S = 0.00025


# --- arms --------------------------------------------------------------------------------------------------
def example_robot_data_dir():
    hits = glob.glob(os.path.join(SWEEP_VENV, "lib", "python3*", "site-packages", "cmeel.prefix", "share",
                                  "example-robot-data", "robots"))
    return hits[0] if hits else None


def arm_list(names, extra=()):
    """[(name, urdf path, tool link)] of the arms asked for: the repository's robot/*.urdf (robot-<stem>),
    example-robot-data's (when .venv-sweep holds it) and extra (PATH or PATH@TOOL, named by the file's stem).
    names: None for all, else the names of those to keep; extra are always kept."""
    arms = [(f"robot-{os.path.splitext(os.path.basename(p))[0]}", p, "tool")
            for p in sorted(glob.glob(os.path.join(REPO_ROOT, "robot", "*.urdf")))]
    erd = example_robot_data_dir()
    if erd:
        arms += [(n, os.path.join(erd, rel), tool) for n, rel, tool in EXAMPLE_ROBOT_DATA_ARMS]
    if names:
        known = {a[0]: a for a in arms}
        missing = [n for n in names if n not in known]
        if missing:
            hint = "" if erd else " (example-robot-data is not installed: scripts/bootstrap.sh --sweep-venv)"
            raise ToolError(f"unknown arm(s) {', '.join(missing)}{hint}; known: {', '.join(known)}")
        arms = [known[n] for n in names]
    for e in extra:   # always swept
        path, _, tool = e.partition("@")
        arms.append((os.path.splitext(os.path.basename(path))[0], os.path.abspath(path), tool or "tool"))
    return arms


class Arm:
    """One arm through the model library: limits, the sampling box, the reach, V and its gradient."""

    def __init__(self, name, urdf, tool):
        from .robotmodel import RobotModel
        self.name, self.urdf, self.tool = name, urdf, tool
        self.model = RobotModel.load(urdf, tool)
        self.n = self.model.num_joints
        lo, hi = self.model.lower.copy(), self.model.upper.copy()
        # limited as the controller's position bound and the plant's stops are: finite lower < upper, whatever
        # the width; a continuous joint gets the box +-2 pi (one turn each way) for the oracle's search only
        self.limited = np.isfinite(lo) & np.isfinite(hi) & (lo < hi)
        self.lower = np.where(self.limited, lo, -2 * math.pi)
        self.upper = np.where(self.limited, hi, 2 * math.pi)
        wide = ~self.limited | (hi - lo >= 4 * math.pi - 1e-6)
        self.sample_lo = np.where(wide, -UNLIMITED_SPAN_RAD, lo + LIMIT_MARGIN_RAD)
        self.sample_hi = np.where(wide, UNLIMITED_SPAN_RAD, hi - LIMIT_MARGIN_RAD)
        self.base = self.model.matrices(np.zeros(self.n))[0][0]   # joint 1's origin (fixed by joint 1)

    def random_q(self, rng):
        return rng.uniform(self.sample_lo, self.sample_hi)

    def condition(self, q):
        s = np.linalg.svd(self.model.jacobian(q), compute_uv=False)
        return s[-1] / s[0]

    def reach(self, rng):
        return max(np.linalg.norm(self.model.pose(self.random_q(rng))[0] - self.base)
                   for _ in range(REACH_SAMPLES))

    def error(self, q, p_t, R_t):
        """eps = [e_p; 1/2 vee(R_t R^T - R R_t^T)] and V."""
        p, R = self.model.pose(q)
        e_p = p_t - p
        Re = R_t @ R.T
        e_o = 0.5 * np.array([Re[2, 1] - Re[1, 2], Re[0, 2] - Re[2, 0], Re[1, 0] - Re[0, 1]])
        cos_th = max(-1.0, min(1.0, 0.5 * (np.trace(Re) - 1.0)))
        return np.concatenate([e_p, e_o]), 0.5 * e_p @ e_p + (1.0 - cos_th)

    def value_grad(self, q, p_t, R_t):
        eps, v = self.error(q, p_t, R_t)
        return v, -self.model.jacobian(q).T @ eps

    def projected_gradient(self, q, p_t, R_t):
        """-J^T eps with the components that push a joint at its limit outward dropped (KKT)."""
        _, g = self.value_grad(q, p_t, R_t)
        g = g.copy()
        at_lo = self.limited & (q <= self.lower + AT_LIMIT_RAD) & (g > 0)
        at_hi = self.limited & (q >= self.upper - AT_LIMIT_RAD) & (g < 0)
        g[at_lo | at_hi] = 0.0
        return g


def quat_of(R):
    from .robotmodel import quaternions
    return [float(x) for x in quaternions(R)]


def rot_of(qwxyz):
    w, x, y, z = qwxyz
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


# --- starts, targets, oracle -------------------------------------------------------------------------------
def arm_rng(seed, arm_name, *more):
    return np.random.default_rng([seed, zlib.crc32(arm_name.encode()), *more])


def well_conditioned(arm, rng, tries=2000):
    for _ in range(tries):
        q = arm.random_q(rng)
        if arm.condition(q) > START_CONDITION:
            return q
    raise ToolError(f"{arm.name}: no start with sigma_min/sigma_max > {START_CONDITION} in {tries} samples")


def singular_configuration(arm, rng, tries=20):
    from scipy.optimize import minimize
    for _ in range(tries):
        q0 = arm.random_q(rng)
        res = minimize(lambda q: math.log(max(arm.condition(q), 1e-300)), q0, method="Powell",
                       bounds=list(zip(arm.sample_lo, arm.sample_hi)),
                       options={"xtol": 1e-8, "ftol": 1e-10, "maxfev": 4000})
        if arm.condition(res.x) < SINGULAR_CONDITION:
            return res.x
    raise ToolError(f"{arm.name}: no configuration with sigma_min/sigma_max < {SINGULAR_CONDITION} found")


def make_cases(arm, seed, start_index, reach):
    """The start and its three targets, from the seeds (seed, arm, start_index) alone."""
    rng = arm_rng(seed, arm.name, start_index)
    q0 = well_conditioned(arm, rng)
    p0, R0 = arm.model.pose(q0)
    q_r = arm.random_q(rng)
    p_r, R_r = arm.model.pose(q_r)
    u = rng.normal(size=3)
    u[2] = abs(u[2])
    u /= np.linalg.norm(u)
    factor = rng.uniform(*BEYOND_FACTOR)
    p_b = arm.base + factor * reach * u
    q_s = singular_configuration(arm, rng)
    p_s, R_s = arm.model.pose(q_s)
    targets = {
        "reachable": {"position": p_r, "rotation": R_r, "from_q": q_r},
        "beyond": {"position": p_b, "rotation": R0, "factor": factor},
        "singular": {"position": p_s, "rotation": R_s, "from_q": q_s, "condition": arm.condition(q_s)},
    }
    return q0, targets


def oracle(arm, p_t, R_t, seed, start_index, extra_starts=()):
    """The smallest V that L-BFGS-B reaches from ORACLE_STARTS seeded random starts and extra_starts."""
    from scipy.optimize import minimize
    rng = arm_rng(seed, arm.name, start_index, 7)
    starts = [arm.random_q(rng) for _ in range(ORACLE_STARTS)] + [np.asarray(q) for q in extra_starts]
    best = None
    minima = []
    for q in starts:
        res = minimize(arm.value_grad, q, args=(p_t, R_t), jac=True, method="L-BFGS-B",
                       bounds=list(zip(arm.lower, arm.upper)), options={"maxiter": 2000, "gtol": 1e-12, "ftol": 1e-15})
        eps, v = arm.error(res.x, p_t, R_t)
        minima.append(float(v))
        if best is None or v < best[0]:
            best = (float(v), res.x.copy(), float(np.linalg.norm(eps[:3])))
    vs = np.sort(minima)
    distinct = int(np.sum(np.diff(vs) > 1e-6)) + 1
    return {"V_min": best[0], "q_min": [float(x) for x in best[1]], "position_error_min_m": best[2],
            "starts": len(starts), "distinct_minima": distinct}


# --- runs --------------------------------------------------------------------------------------------------
def scenario_text(arm, name, q0, target, paper_rate=False, position_resolve=True):
    import yaml
    doc = {
        "name": name,
        "description": f"sweep: {arm.name}, {name}",
        "duration": DURATION_S,
        "robot": {"urdf": os.path.abspath(arm.urdf), "tool_link": arm.tool},
        # position_resolve acts only with the position bound, i.e. with --actuators real
        "controller": dict(CONTROLLER, scheme="hdrac", arrival_rate=not paper_rate, position_resolve=position_resolve),
        "plant": {"physics_step": PHYSICS_STEP_S},
        "initial": {"joints": [float(x) for x in q0]},
        "target": {"position": [float(x) for x in target["position"]],
                   "orientation": quat_of(target["rotation"]), "use_orientation": True},
    }
    return yaml.safe_dump(doc, sort_keys=False)


def convergence_time(log):
    """The first status time from which both errors stay below the thresholds to the end, else None."""
    ss = log.status
    t = log.status_time()
    ok = (np.asarray(ss["position_error"]) < CONVERGED_M) & (np.asarray(ss["orientation_error"]) < CONVERGED_RAD)
    if not len(ok) or not ok[-1]:
        return None
    bad = np.nonzero(~ok)[0]
    return float(t[bad[-1] + 1]) if len(bad) else float(t[0])


def run_one(job, slot, url_base_port, hdrac):
    """Launch one run on slot's port and prefix; its figures and verdict."""
    from . import logread, metrics
    port = url_base_port + slot
    prefix = f"SWEEP{slot}_"
    url = f"udpm://239.255.76.67:{port}?ttl=0"
    cmd = [hdrac, "launch", job["scenario"], "--scheme", job["scheme"], "--actuators", job["actuators"],
           "--log", job["log"], "--lcm-url", url, "--channel-prefix", prefix, "-q"]
    t0 = time.monotonic()
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    res = {k: job[k] for k in ("arm", "seed", "start", "target", "scheme", "actuators", "scenario", "log")}
    res["launch_rc"] = r.returncode
    res["channel_prefix"] = prefix
    res["wall_s"] = round(time.monotonic() - t0, 2)
    if r.returncode != 0:
        res["launch_output"] = (r.stdout + r.stderr).strip()[-600:]
    try:
        log = logread.read_log(job["log"], prefix)
        m = metrics.compute(log)
    except Exception as e:  # noqa: BLE001  (a run without a readable log fails as a fault)
        res.update(fault=True, verdict=False, reasons=[f"no readable log: {e}"])
        return res, None
    res["final_position_error_m"] = float(log.status["position_error"][-1]) if log.has("status") else None
    res["final_orientation_error_rad"] = (float(log.status["orientation_error"][-1])
                                          if log.has("status") else None)
    res["rms_last_1s_rad_s"] = m.get("joint_speed_rms_last_1s_rad_s")
    res["fault_mask"] = (m.get("faults") or {}).get("mask", 0)
    res["states_unanswered"] = m.get("states_unanswered")
    res["commands_clipped"] = m.get("commands_clipped")
    res["final_joints"] = m.get("final_joints_rad")
    res["converged_at_s"] = convergence_time(log) if log.has("status") else None
    rep = subprocess.run([build_program("hdrac-replay"), job["log"], "--channel-prefix", prefix, "--json"],
                         capture_output=True, text=True, timeout=600)
    try:
        rj = json.loads(rep.stdout)
    except ValueError:
        rj = {}
    res["replay_bit_identical"] = bool(rep.returncode == 0 and rj.get("bit_identical"))
    res["replay_compared"] = rj.get("compared")
    return res, m


def judge(arm, res, target, orc):
    reasons = []
    fault = res["launch_rc"] != 0 or bool(res.get("fault_mask")) or (res.get("states_unanswered") or 0) > 0
    if fault:
        reasons.append(f"fault (launch exit {res['launch_rc']}, fault mask {res.get('fault_mask')}, "
                       f"unanswered {res.get('states_unanswered')})")
    if res["actuators"] == "real" and (res.get("commands_clipped") or 0) != 0:
        reasons.append(f"{res['commands_clipped']} commands clipped")
    if res["target"] in ("reachable", "singular"):
        t = res.get("converged_at_s")
        if t is None or t > CONVERGED_BY_S:
            reasons.append(f"not converged by {CONVERGED_BY_S} s (final {res.get('final_position_error_m', 0):.3g} m, "
                           f"{res.get('final_orientation_error_rad', 0):.3g} rad)")
    elif res.get("final_joints") is not None:
        q = np.asarray(res["final_joints"])
        g = arm.projected_gradient(q, target["position"], target["rotation"])
        eps, v = arm.error(q, target["position"], target["rotation"])
        res["stationarity"] = float(np.abs(g).max())
        res["V_final"] = float(v)
        res["gap_V"] = float(v - orc["V_min"])
        res["gap_position_m"] = float(np.linalg.norm(eps[:3]) - orc["position_error_min_m"])
        if (res.get("rms_last_1s_rad_s") or math.inf) >= REST_RMS_RAD_S:
            reasons.append(f"not at rest (RMS {res.get('rms_last_1s_rad_s', math.nan):.3g} rad/s)")
        if res["stationarity"] >= STATIONARY_TOL:
            reasons.append(f"not a stationary point (|J^T eps| {res['stationarity']:.3g})")
    res["fault"] = fault
    res["reasons"] = reasons
    res["verdict"] = not reasons
    return res


def limit_violation(arm, q):
    """How far q lies outside the URDF's position limits, rad (0 within them)."""
    q = np.asarray(q, dtype=float)
    v = np.maximum(arm.lower - q, q - arm.upper)
    return float(max(0.0, np.max(np.where(arm.limited, v, 0.0))))


def urdf_of(info):
    r = info["urdf_rel"]
    if r.startswith("example-robot-data:"):
        return os.path.join(example_robot_data_dir() or "", r.split(":", 1)[1])
    return r if os.path.isabs(r) else os.path.join(REPO_ROOT, r)


def annotate(arm, runs):
    for r in runs:
        if r.get("final_joints") is not None:
            r["final_limit_violation_rad"] = limit_violation(arm, r["final_joints"])


def fmt_rate(rs):
    return f"{sum(r['verdict'] for r in rs)}/{len(rs)}" if rs else "-"


def arm_markdown(arm_name, info, runs):
    lines = [f"## {arm_name}", "", f"{info['urdf_rel']} (tool link `{info['tool']}`, {info['joints']} joints, "
             f"reach {info['reach_m']:.3f} m), seed {info['seed']}, starts {info['starts']}", "",
             "| target | scheme | actuators | pass | faults | worst |", "|---|---|---|---|---|---|"]
    for tg in TARGETS:
        for sc in info["schemes"]:
            for ac in info["actuators"]:
                rs = [r for r in runs if r["target"] == tg and r["scheme"] == sc and r["actuators"] == ac]
                if not rs:
                    continue
                if tg == "beyond":
                    w = max(rs, key=lambda r: r.get("stationarity", math.inf))
                    worst = (f"RMS {w.get('rms_last_1s_rad_s', math.nan):.2g} rad/s, |J^T eps| "
                             f"{w.get('stationarity', math.nan):.2g}, gap {w.get('gap_position_m', math.nan) * 1e3:.3g} mm "
                             f"(start {w['start']})")
                else:
                    w = max(rs, key=lambda r: r.get("final_position_error_m") or math.inf)
                    worst = (f"{(w.get('final_position_error_m') or math.nan):.2g} m, "
                             f"{(w.get('final_orientation_error_rad') or math.nan):.2g} rad, converged at "
                             f"{w.get('converged_at_s')} s (start {w['start']})")
                lines.append(f"| {tg} | {sc} | {ac} | {fmt_rate(rs)} | {sum(r['fault'] for r in rs)} | {worst} |")
    rest = [r for r in runs if r["target"] == "beyond" and r["verdict"]]
    if rest:
        gaps = ", ".join(f"{r['gap_V']:.2g} ({r['gap_position_m'] * 1e3:.3g} mm)" for r in rest)
        glob_ = sum(abs(r["gap_V"]) < 1e-6 for r in rest)
        below = sum(r["gap_V"] <= -1e-6 for r in rest)
        lines += ["", f"Beyond reach, at rest at a stationary point: {len(rest)} runs; {glob_} at the oracle's "
                  f"minimum (|V - V_min| < 1e-6), {below} below it; V - V_min (and the tool point's distance "
                  f"to the target beyond the minimum's): {gaps}."]
    out_lim = [r for r in runs if (r.get("final_limit_violation_rad") or 0) > 1e-3]
    if out_lim:
        w = max(out_lim, key=lambda r: r["final_limit_violation_rad"])
        lines += ["", f"{len(out_lim)} runs end outside the URDF's position limits (worst "
                  f"{w['final_limit_violation_rad']:.3g} rad: start {w['start']} {w['target']} {w['scheme']} "
                  f"{w['actuators']}); the oracle keeps to the limits, so their V can be below its minimum."]
    fails = [r for r in runs if not r["verdict"]]
    if fails:
        lines += ["", "Failures (reproduce: `tools/hdrac sweep --arms ARM --seed SEED --first-start START "
                  "--starts 1`, or `tools/hdrac launch SCENARIO --scheme S --actuators A`):", ""]
        for r in fails:
            lines.append(f"- start {r['start']} {r['target']} {r['scheme']} {r['actuators']}: "
                         f"{'; '.join(r['reasons'])}")
    return "\n".join(lines) + "\n"


def overview_markdown(infos, results):
    """One table: a row per (target, scheme, actuators), a column per arm, the pass rate in each cell."""
    arms = list(infos)
    head = ["| target | scheme | actuators | " + " | ".join(arms) + " | all |",
            "|---|---|---|" + "---|" * (len(arms) + 1)]
    rows = []
    for tg in TARGETS:
        for sc in sorted({r["scheme"] for r in results}, key=lambda x: (x != "hdrac", x)):
            for ac in ACTUATORS:
                sel = [r for r in results if r["target"] == tg and r["scheme"] == sc and r["actuators"] == ac]
                if not sel:
                    continue
                cells = [fmt_rate([r for r in sel if r["arm"] == n]) for n in arms]
                rows.append(f"| {tg} | {sc} | {ac} | " + " | ".join(cells) + f" | {fmt_rate(sel)} |")
    replayed = lambda rs: f"{sum(bool(r.get('replay_bit_identical')) for r in rs)}/{len(rs)}"  # noqa: E731
    if any("replay_bit_identical" in r for r in results):
        rows.append("| logs replayed bit for bit | | | " + " | ".join(replayed([r for r in results if r["arm"] == n])
                                                               for n in arms) + f" | {replayed(results)} |")
    nofault = lambda rs: f"{sum(not r['fault'] for r in rs)}/{len(rs)}"  # noqa: E731
    rows.append("| runs without a fault | | | " + " | ".join(nofault([r for r in results if r["arm"] == n]) for n in arms)
                + f" | {nofault(results)} |")
    return "\n".join(head + rows) + "\n"


def report(out_dir):
    """summary.md rebuilt from the per-arm JSON files a sweep wrote in out_dir."""
    summary = json.load(open(os.path.join(out_dir, "summary.json")))
    infos, results = {}, []
    for name in summary["arms"]:
        doc = json.load(open(os.path.join(out_dir, f"{name}.json")))
        infos[name] = doc
        arms, _ = load_arms([(name, urdf_of(doc), doc["tool"])])
        if arms:
            annotate(arms[0], doc["runs"])
        results += doc["runs"]
    md = [f"# Sweep, seed {summary['seed']}: {summary['runs']} runs in {summary['elapsed_s']:.0f} s, "
          f"{summary['passed']} passed", "", overview_markdown(infos, results)]
    md += [arm_markdown(n, infos[n], [r for r in results if r["arm"] == n]) for n in infos]
    if summary["refused"]:
        md += ["## Not loaded", ""] + [f"- {r['arm']} ({rel(r['urdf'])}): {r['reason']}" for r in summary["refused"]]
    with open(os.path.join(out_dir, "summary.md"), "w") as f:
        f.write("\n".join(md) + "\n")
    print(os.path.join(out_dir, "summary.md"))
    return 0


def parser():
    p = argparse.ArgumentParser(prog="hdrac sweep", description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--arms", help="comma-separated arm names (default: all; --list shows them)")
    p.add_argument("--urdf", action="append", default=[], metavar="PATH[@TOOL]",
                   help="one more arm: a URDF and its tool link (default tool); named by the file's stem")
    p.add_argument("--report", metavar="DIR", help="rebuild DIR/summary.md from the tables a sweep wrote there")
    p.add_argument("--list", action="store_true", help="list the arms, loaded or with the loader's reason")
    p.add_argument("--starts", type=int, default=3, help="starts per arm (default 3)")
    p.add_argument("--first-start", type=int, default=0, help="index of the first start (default 0)")
    p.add_argument("--seed", type=int, default=1, help="the sweep's seed (default 1)")
    p.add_argument("--targets", default=",".join(TARGETS), help=f"default {','.join(TARGETS)}")
    p.add_argument("--schemes", default=",".join(SCHEMES), help=f"default {','.join(SCHEMES)}")
    p.add_argument("--actuators", default=",".join(ACTUATORS), help=f"default {','.join(ACTUATORS)}")
    p.add_argument("--paper-rate", action="store_true",
                   help="HDRAC with the paper's rho_r (29) instead of controller.arrival_rate (the default here)")
    p.add_argument("--no-position-resolve", action="store_true",
                   help="real actuators: the position bound scales the whole pull (controller.position_resolve "
                        "off; on is the default here)")
    p.add_argument("--jobs", type=int, default=2, help="runs at a time (default 2; at most 2)")
    p.add_argument("--port", type=int, default=7700, help="LCM port of the first slot (default 7700)")
    p.add_argument("-o", "--output", default=os.path.join(REPO_ROOT, "out", "sweep"), help="default out/sweep")
    return p


def load_arms(arms):
    loaded, refused = [], []
    for name, urdf, tool in arms:
        try:
            loaded.append(Arm(name, urdf, tool))
        except ToolError as e:
            refused.append({"arm": name, "urdf": urdf, "reason": str(e).splitlines()[0]})
    return loaded, refused


def rel(path):
    erd = example_robot_data_dir()
    if erd and path.startswith(erd):
        return "example-robot-data:" + os.path.relpath(path, erd)
    return os.path.relpath(path, REPO_ROOT)


def main(argv):
    from . import launch
    a = parser().parse_args(argv)
    split = lambda s, allowed, what: [x for x in s.split(",") if x] if all(  # noqa: E731
        x in allowed for x in s.split(",") if x) else (_ for _ in ()).throw(ToolError(f"--{what}: one of {allowed}"))
    targets, schemes = split(a.targets, TARGETS, "targets"), split(a.schemes, schema.names("controller.scheme"), "schemes")
    actuators = split(a.actuators, tuple(launch.ACTUATORS), "actuators")
    if a.report:
        return report(a.report)
    if not 1 <= a.jobs <= 2:
        raise ToolError("--jobs: 1 or 2 (two cores)")
    arms, refused = load_arms(arm_list(a.arms.split(",") if a.arms else None, a.urdf))
    if a.list:
        for arm in arms:
            print(f"{arm.name}: {arm.n} joints, {rel(arm.urdf)}, tool {arm.tool}")
        for r in refused:
            print(f"{r['arm']}: not loaded: {r['reason']}")
        return 0
    t_start = time.monotonic()
    os.makedirs(a.output, exist_ok=True)
    hdrac = os.path.join(REPO_ROOT, "tools", "hdrac")
    jobs, cases, infos = [], {}, {}
    for arm in arms:
        reach = arm.reach(arm_rng(a.seed, arm.name, 10 ** 6))
        d = os.path.join(a.output, arm.name)
        os.makedirs(d, exist_ok=True)
        infos[arm.name] = {"urdf_rel": rel(arm.urdf), "tool": arm.tool, "joints": arm.n, "reach_m": reach,
                           "seed": a.seed, "starts": a.starts, "schemes": schemes, "actuators": actuators,
                           "arrival_rate": not a.paper_rate, "position_resolve": not a.no_position_resolve}
        for k in range(a.first_start, a.first_start + a.starts):
            q0, tg = make_cases(arm, a.seed, k, reach)
            for t in targets:
                name = f"{arm.name}-s{a.seed}-{k}-{t}"
                scen = os.path.join(d, name + ".yaml")
                with open(scen, "w") as f:
                    f.write(scenario_text(arm, name, q0, tg[t], a.paper_rate, not a.no_position_resolve))
                cases[(arm.name, k, t)] = (q0, tg[t])
                for sc in schemes:
                    for ac in actuators:
                        jobs.append({"arm": arm.name, "seed": a.seed, "start": k, "target": t, "scheme": sc,
                                     "actuators": ac, "scenario": scen,
                                     "log": os.path.join(d, f"{name}-{sc}-{ac}.lcmlog")})
    print(f"sweep: {len(arms)} arms, {len(jobs)} runs, {a.jobs} at a time", flush=True)
    for r in refused:
        print(f"sweep: {r['arm']} not loaded: {r['reason']}", flush=True)
    by_arm = {arm.name: arm for arm in arms}
    oracles = {}
    slots = queue.Queue()
    for s in range(a.jobs):
        slots.put(s)

    def work(job):
        s = slots.get()
        try:
            return run_one(job, s, a.port, hdrac)
        finally:
            slots.put(s)

    results = []
    with concurrent.futures.ThreadPoolExecutor(max_workers=a.jobs) as ex:
        futs = [ex.submit(work, j) for j in jobs]
        for i, fut in enumerate(futs):
            res, _ = fut.result()
            arm = by_arm[res["arm"]]
            q0, tg = cases[(res["arm"], res["start"], res["target"])]
            orc = None
            if res["target"] == "beyond":
                key = (res["arm"], res["start"])
                if key not in oracles:
                    oracles[key] = oracle(arm, tg["position"], tg["rotation"], a.seed, res["start"], [q0])
                orc = oracles[key]
            if "verdict" not in res:
                judge(arm, res, tg, orc)
            results.append(res)
            print(f"[{i + 1}/{len(jobs)}] {res['arm']} start {res['start']} {res['target']} {res['scheme']} "
                  f"{res['actuators']}: {'pass' if res['verdict'] else 'fails: ' + '; '.join(res['reasons'])}",
                  flush=True)
    elapsed = time.monotonic() - t_start
    summary = {"seed": a.seed, "elapsed_s": round(elapsed, 1), "runs": len(results),
               "passed": sum(r["verdict"] for r in results), "refused": refused,
               "tolerances": {"stationary": STATIONARY_TOL, "converged_m": CONVERGED_M,
                              "converged_rad": CONVERGED_RAD, "converged_by_s": CONVERGED_BY_S,
                              "rest_rms_rad_s": REST_RMS_RAD_S, "start_condition": START_CONDITION,
                              "singular_condition": SINGULAR_CONDITION, "duration_s": DURATION_S},
               "arms": {}}
    md_all = [f"# Sweep, seed {a.seed}: {len(results)} runs in {elapsed:.0f} s, "
              f"{summary['passed']} passed", "", overview_markdown(infos, results)]
    for name, info in infos.items():
        runs = [r for r in results if r["arm"] == name]
        annotate(by_arm[name], runs)
        orcs = {str(k[1]): v for k, v in oracles.items() if k[0] == name}
        doc = dict(info, runs=runs, oracles=orcs, passed=sum(r["verdict"] for r in runs), total=len(runs))
        summary["arms"][name] = {"passed": doc["passed"], "total": doc["total"]}
        with open(os.path.join(a.output, f"{name}.json"), "w") as f:
            json.dump(doc, f, indent=1)
        md = arm_markdown(name, info, runs)
        with open(os.path.join(a.output, f"{name}.md"), "w") as f:
            f.write(md)
        md_all.append(md)
    if refused:
        md_all += ["## Not loaded", ""] + [f"- {r['arm']} ({rel(r['urdf'])}): {r['reason']}" for r in refused]
    with open(os.path.join(a.output, "summary.json"), "w") as f:
        json.dump(summary, f, indent=1)
    with open(os.path.join(a.output, "summary.md"), "w") as f:
        f.write("\n".join(md_all) + "\n")
    print(f"sweep: {summary['passed']}/{len(results)} runs passed in {elapsed:.0f} s; "
          f"{os.path.join(a.output, 'summary.md')}")
    return 0
