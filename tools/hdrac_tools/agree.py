"""tools/hdrac agree LOG: the torques a run applied, fed open loop from the run's first state to the plant's two
engines (ODE, MuJoCo: libhdrac_plant_c, the same PlantN the daemon steps, torque held over each period) and
to two references that integrate forward dynamics by classical RK4 at the same physics step with the same
held torque: Pinocchio's ABA (the test venv's `pin`, tools/hdrac_tools/agree_pinocchio.py) and the
project's own model (`forward_dynamics` of libhdrac_robot_c, an independent code path from both engines but
not from the controller's model). After each period it compares the states of every pair: the largest
|q_a - q_b| over the run relative to the reference's largest |q| of the run, the same for q̇, and for the
whole state (q, q̇) relative to its largest entry. The logged states themselves are one more column ("log",
compared up to a disturbance kick, which the log holds and the torques do not). A run's payload
(plant.mismatch.payload) is in every column: both engines carry it (hdrac_plant_open_payload), the model's
RK4 integrates the model with it merged (hdrac_plant_model_forward_dynamics), Pinocchio adds the point mass
to its own model's last joint at the tool frame.

    hdrac agree LOG [--duration S] [--physics-step S] [--ode-erp ERP] [--ode-divisors K,K,...] [--perturb RAD]
                    [--no-pinocchio] [--bound A-B=REL]... [--json]

--bound fails the run (exit 1) when a pair's state difference exceeds REL; pairs are named by the columns
ode, mujoco, ode_erp (with --ode-erp), ode/K (with --ode-divisors), pinocchio, model, model+ (with --perturb),
log.

--ode-divisors runs ODE again at the physics step divided by each K (the references stay at the run's step,
where they are exact to rounding) and reports ODE's convergence: its state difference to the reference at
each step, the order between successive steps (log of the ratio of differences over log of the ratio of
steps), ODE's wall time per simulated second, the difference left when the two finest steps are extrapolated
to a step of 0 at first order (Richardson), and, from the last order, the step and the time per simulated
second that a difference of 1e-6 would take."""
import argparse
import ctypes
import json
import os
import math
import subprocess
import sys
import time

import numpy as np

from . import logread
from .rk4 import rk4_step
from .paths import REPO_ROOT, ToolError, build_dir
from .robotmodel import urdf_of_config

_D = ctypes.POINTER(ctypes.c_double)
FLAG_BRAKING = 1


def _ptr(a):
    return a.ctypes.data_as(_D)


def _lib(name):
    path = os.path.join(build_dir(), "lib", name)
    if not os.path.isfile(path):
        raise ToolError(f"{path} is not built; run make build (or ninja -C {build_dir()} "
                        f"{name[3:-3]}) or set HDRAC_BUILD_DIR")
    return ctypes.CDLL(path)


class Run:
    """What the open-loop runs need of a log: the model, gravity, period, physics step, the first state and
    the torque applied over each period after it."""

    def __init__(self, path, duration, physics_step=None):
        log = logread.read_log(path, None)
        cfg = log.config("plant") or log.config("controller")
        if cfg is None:
            raise ToolError(f"{path}: no HDRAC_CONFIG: the run's model, period and physics step are unknown")
        robot = cfg.get("robot")
        self.urdf = urdf_of_config(cfg)
        self.tool_link = (robot.get("tool_link") if isinstance(robot, dict) else None) or "tool"
        self.gravity = np.array(cfg.get("gravity", [0, 0, -9.81]), dtype=float)
        self.period = float(logread.lookup(cfg, "controller.period", "period") or 0.003)
        self.physics_step = physics_step or float(logread.lookup(cfg, "plant.physics_step") or 0.001)
        self.substeps = int(round(self.period / self.physics_step))
        if self.substeps < 1 or abs(self.substeps * self.physics_step - self.period) > 1e-9 * self.period:
            raise ToolError(f"the physics step {self.physics_step:g} s does not divide the period {self.period:g} s")
        st = log.state
        if len(st.get("seq", ())) < 2:
            raise ToolError(f"{path}: fewer than two states")
        if np.any(np.diff(st["seq"]) != 1):
            raise ToolError(f"{path}: the states are not one per period (a resend or a gap): not a lockstep log")
        n = int(round(duration / self.period)) if duration else len(st["seq"]) - 1
        n = min(n, len(st["seq"]) - 1)
        if np.any(st["flags"][1:n + 1] & FLAG_BRAKING):
            raise ToolError(f"{path}: the plant braked within the first {n} periods: no held torque to replay")
        self.q_log = np.array(st["position"][:n + 1], dtype=float)
        self.qd_log = np.array(st["velocity"][:n + 1], dtype=float)
        self.torques = np.array(st["torque_applied"][1:n + 1], dtype=float)
        self.periods = n
        mm = logread.lookup(cfg, "plant.mismatch") or {}
        # the payload (kg at the tool point) is in every open-loop run: the engines carry it as the plant did,
        # the references integrate the model with it merged
        self.payload = float(mm.get("payload") or 0)
        # what the plant added that the open-loop runs leave out (torque_applied carries the noise, not the
        # friction): the log column then differs by it too
        self.mismatch = [k for k in ("friction",) if np.any(np.asarray(mm.get(k) or 0, dtype=float) != 0)]
        kick = cfg.get("disturbance") or {}
        # the plant added the kick to the logged rates, not to the torque: the log column stops before it
        self.kick_period = None
        if kick.get("enabled") and float(kick.get("time", 0)) < n * self.period:
            self.kick_period = int(np.ceil(float(kick["time"]) / self.period - 1e-9))


def engine_run(run, engine, ode_erp=None, physics_step=None):
    """The engine's states after each period, its version, and its wall seconds over the periods (the ctypes
    call per period included)."""
    lib = _lib("libhdrac_plant_c.so")
    lib.hdrac_plant_open.restype = ctypes.c_void_p
    lib.hdrac_plant_open.argtypes = [ctypes.c_char_p, ctypes.c_char_p, ctypes.c_char_p, _D, ctypes.c_double,
                                     ctypes.c_double, _D, _D, ctypes.c_char_p, ctypes.c_int]
    lib.hdrac_plant_open_payload.restype = ctypes.c_void_p
    lib.hdrac_plant_open_payload.argtypes = [ctypes.c_char_p, ctypes.c_char_p, ctypes.c_char_p, _D, ctypes.c_double,
                                             ctypes.c_double, _D, _D, ctypes.c_double, ctypes.c_char_p, ctypes.c_int]
    lib.hdrac_plant_open_ode_erp.restype = ctypes.c_void_p
    lib.hdrac_plant_open_ode_erp.argtypes = [ctypes.c_char_p, ctypes.c_char_p, _D, ctypes.c_double, ctypes.c_double,
                                             _D, _D, ctypes.c_double, ctypes.c_char_p, ctypes.c_int]
    lib.hdrac_plant_free.argtypes = [ctypes.c_void_p]
    lib.hdrac_plant_free.restype = None
    lib.hdrac_plant_step.argtypes = [ctypes.c_void_p, _D]
    lib.hdrac_plant_state.argtypes = [ctypes.c_void_p, _D, _D]
    lib.hdrac_plant_engine.argtypes = [ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int]
    err = ctypes.create_string_buffer(1024)
    q0, qd0 = np.ascontiguousarray(run.q_log[0]), np.ascontiguousarray(run.qd_log[0])
    step = physics_step or run.physics_step
    if ode_erp is not None and run.payload:
        raise ToolError("--ode-erp: not with a payload (the run's plant.mismatch.payload)")
    if ode_erp is None:
        h = lib.hdrac_plant_open_payload(os.fsencode(run.urdf), run.tool_link.encode(), engine.encode(),
                                         _ptr(run.gravity), run.period, step, _ptr(q0), _ptr(qd0), run.payload, err,
                                         len(err))
    else:
        h = lib.hdrac_plant_open_ode_erp(os.fsencode(run.urdf), run.tool_link.encode(), _ptr(run.gravity),
                                         run.period, step, _ptr(q0), _ptr(qd0), ode_erp, err, len(err))
    if not h:
        raise ToolError(f"{engine}: {err.value.decode(errors='replace')}")
    try:
        lib.hdrac_plant_engine(h, err, len(err))
        version = err.value.decode()
        n = q0.size
        qs, qds = [q0.copy()], [qd0.copy()]
        q, qd = np.zeros(n), np.zeros(n)
        torques = [np.ascontiguousarray(tau) for tau in run.torques]
        wall = 0.0
        for k, tau in enumerate(torques):
            t0 = time.perf_counter()
            ok = lib.hdrac_plant_step(h, _ptr(tau))
            wall += time.perf_counter() - t0
            if ok != 0:
                raise ToolError(f"{engine}: the engine failed in period {k}")
            lib.hdrac_plant_state(h, _ptr(q), _ptr(qd))
            qs.append(q.copy())
            qds.append(qd.copy())
        return version, np.array(qs), np.array(qds), wall
    finally:
        lib.hdrac_plant_free(h)


def payload_dynamics(run):
    """The forward dynamics of the model with the run's payload merged (hdrac_plant_model_forward_dynamics of a
    plant of libhdrac_plant_c, which merges it as the engines do), and what frees it."""
    lib = _lib("libhdrac_plant_c.so")
    lib.hdrac_plant_open_payload.restype = ctypes.c_void_p
    lib.hdrac_plant_open_payload.argtypes = [ctypes.c_char_p, ctypes.c_char_p, ctypes.c_char_p, _D, ctypes.c_double,
                                             ctypes.c_double, _D, _D, ctypes.c_double, ctypes.c_char_p, ctypes.c_int]
    lib.hdrac_plant_free.argtypes = [ctypes.c_void_p]
    lib.hdrac_plant_free.restype = None
    lib.hdrac_plant_model_forward_dynamics.argtypes = [ctypes.c_void_p, _D, _D, _D, _D]
    err = ctypes.create_string_buffer(1024)
    q0, qd0 = np.ascontiguousarray(run.q_log[0]), np.ascontiguousarray(run.qd_log[0])
    h = lib.hdrac_plant_open_payload(os.fsencode(run.urdf), run.tool_link.encode(), b"mujoco", _ptr(run.gravity),
                                     run.period, run.physics_step, _ptr(q0), _ptr(qd0), run.payload, err, len(err))
    if not h:
        raise ToolError(f"model: {err.value.decode(errors='replace')}")
    out = np.zeros(q0.size)

    def fd(q, qd, tau):
        if lib.hdrac_plant_model_forward_dynamics(h, _ptr(q), _ptr(qd), _ptr(tau), _ptr(out)) != 0:
            raise ToolError("model: forward dynamics failed")
        return out.copy()

    return fd, lambda: lib.hdrac_plant_free(h)


def model_run(run, perturb=0.0):
    """RK4 of the project's model's forward dynamics (libhdrac_robot_c; with a payload, the model with it
    merged, libhdrac_plant_c), the torque held per period; from the run's first q plus `perturb` rad on every
    joint."""
    if run.payload:
        fd, free = payload_dynamics(run)
        try:
            return rk4_run(run, perturb, fd, f"hdrac model with {run.payload:g} kg at the tool point, RK4")
        finally:
            free()
    lib = _lib("libhdrac_robot_c.so")
    lib.hdrac_model_load_tool.restype = ctypes.c_void_p
    lib.hdrac_model_load_tool.argtypes = [ctypes.c_char_p, ctypes.c_char_p, ctypes.c_char_p, ctypes.c_int]
    lib.hdrac_model_free.argtypes = [ctypes.c_void_p]
    lib.hdrac_model_free.restype = None
    lib.hdrac_model_forward_dynamics.argtypes = [ctypes.c_void_p, _D, _D, _D, _D, _D]
    err = ctypes.create_string_buffer(1024)
    h = lib.hdrac_model_load_tool(os.fsencode(run.urdf), run.tool_link.encode(), err, len(err))
    if not h:
        raise ToolError(f"model: {err.value.decode(errors='replace')}")
    g = np.ascontiguousarray(run.gravity)
    out = np.zeros(run.q_log.shape[1])

    def fd(q, qd, tau):
        if lib.hdrac_model_forward_dynamics(h, _ptr(q), _ptr(qd), _ptr(tau), _ptr(g), _ptr(out)) != 0:
            raise ToolError("model: forward_dynamics failed")
        return out.copy()

    try:
        return rk4_run(run, perturb, fd, "hdrac model, RK4")
    finally:
        lib.hdrac_model_free(h)


def rk4_run(run, perturb, fd, name):
    """Classical RK4 of qdd = fd(q, qd, tau) at the physics step, each period's torque held over its steps."""
    def f(q, qd, tau):
        q, qd = np.ascontiguousarray(q), np.ascontiguousarray(qd)
        return qd, fd(q, qd, tau)

    dt = run.period / run.substeps
    q, qd = run.q_log[0] + perturb, run.qd_log[0].copy()
    qs, qds = [q.copy()], [qd.copy()]
    for tau in run.torques:
        tau = np.ascontiguousarray(tau)
        for _ in range(run.substeps):
            q, qd = rk4_step(f, q, qd, tau, dt)
        qs.append(q.copy())
        qds.append(qd.copy())
    return name, np.array(qs), np.array(qds)


def pinocchio_python():
    return os.path.join(REPO_ROOT, ".venv-test", "bin", "python")


def pinocchio_run(run):
    py = pinocchio_python()
    if not os.access(py, os.X_OK):
        raise ToolError(f"{py} not found: the Pinocchio reference needs the test venv (scripts/bootstrap.sh "
                        f"--test-venv), or give --no-pinocchio")
    job = {"urdf": run.urdf, "tool_link": run.tool_link, "gravity": run.gravity.tolist(),
           "dt": run.period / run.substeps, "substeps": run.substeps, "q0": run.q_log[0].tolist(),
           "qd0": run.qd_log[0].tolist(), "torques": run.torques.tolist(), "payload": run.payload}
    p = subprocess.run([py, os.path.join(os.path.dirname(os.path.abspath(__file__)), "agree_pinocchio.py")],
                       input=json.dumps(job), capture_output=True, text=True)
    if p.returncode != 0:
        raise ToolError(f"pinocchio: {(p.stderr.strip().splitlines() or ['failed'])[-1]}")
    out = json.loads(p.stdout)
    with_kg = f", {run.payload:g} kg at the tool frame" if run.payload else ""
    return f"Pinocchio {out['version']} ABA{with_kg}, RK4", np.array(out["q"]), np.array(out["qd"])


def differences(a, b, scale, upto):
    """The largest q, q̇ and state differences after each period up to period `upto`, each relative to the
    largest entry of scale's q, q̇ and state over the same periods."""
    (qa, va), (qb, vb), (qs, vs) = ((q[:upto + 1], v[:upto + 1]) for q, v in (a, b, scale))
    dq, dv = float(np.abs(qa - qb).max()), float(np.abs(va - vb).max())
    sq, sv = float(np.abs(qs).max()), float(np.abs(vs).max())
    return {"q": dq / sq, "qd": dv / sv, "state": max(dq, dv) / max(sq, sv), "q_abs_rad": dq, "qd_abs_rad_s": dv}


def convergence(run, ode, ref, divisors, states, target=1e-6):
    """ODE's state difference to `ref` at the run's step (ode: its column) and at the step divided by each
    of `divisors` (states: {K: (q, q̇, wall s)}), the order between successive steps, the wall time per
    simulated second, and the step and time per simulated second a difference of `target` would need at the
    last order."""
    seconds = run.periods * run.period
    rows = [{"divisor": 1, "physics_step_s": run.physics_step,
             "state": differences(ode[:2], ref, ref, run.periods)["state"], "wall_per_sim_s": ode[2] / seconds}]
    for k in divisors:
        q, qd, wall = states[k]
        rows.append({"divisor": k, "physics_step_s": run.physics_step / k,
                     "state": differences((q, qd), ref, ref, run.periods)["state"], "wall_per_sim_s": wall / seconds})
    for a, b in zip(rows, rows[1:]):
        b["order"] = (math.log(a["state"] / b["state"]) / math.log(a["physics_step_s"] / b["physics_step_s"])
                      if a["state"] > 0 and b["state"] > 0 else None)
    out = {"reference_step_s": run.physics_step, "steps": rows, "target": target}
    # Richardson's extrapolation of the two finest steps for a first-order error: what is left of ODE's
    # difference once the term in h is cancelled (a floor of the torque's or the joints' modelling would stay)
    prev = (ode[0], ode[1]) if len(divisors) == 1 else states[divisors[-2]][:2]
    fine_q, fine_qd = states[divisors[-1]][:2]
    r = rows[-2]["physics_step_s"] / rows[-1]["physics_step_s"]
    extrap = (fine_q + (fine_q - prev[0]) / (r - 1), fine_qd + (fine_qd - prev[1]) / (r - 1))
    out["first_order_extrapolation_state"] = differences(extrap, ref, ref, run.periods)["state"]
    last = rows[-1]
    p = last.get("order")
    if p and p > 0 and last["state"] > target:
        h = last["physics_step_s"] * (target / last["state"]) ** (1 / p)
        out["target_step_s"] = h
        out["target_wall_per_sim_s"] = last["wall_per_sim_s"] * last["physics_step_s"] / h
    return out


def main(argv):
    ap = argparse.ArgumentParser(prog="hdrac agree", description=__doc__.split("\n\n")[0])
    ap.add_argument("log")
    ap.add_argument("--duration", type=float, default=1.0, help="seconds of the run to replay (default 1)")
    ap.add_argument("--physics-step", type=float, metavar="S",
                    help="the engines' and references' step instead of the run's plant.physics_step")
    ap.add_argument("--no-pinocchio", action="store_true", help="leave the Pinocchio reference out")
    ap.add_argument("--perturb", type=float, metavar="RAD",
                    help="one more column, model+: the model's run from the first q plus RAD on every joint (how "
                         "much the open loop amplifies a difference of the start)")
    ap.add_argument("--ode-erp", type=float, metavar="ERP",
                    help="one more column, ode_erp: ODE with this error reduction parameter (the plant's is 0.8)")
    ap.add_argument("--ode-divisors", metavar="K,K,...",
                    help="ODE again at the physics step divided by each K (whole numbers > 1): columns ode/K and "
                         "ODE's order of convergence against the reference")
    ap.add_argument("--bound", action="append", default=[], metavar="A-B=REL",
                    help="fail when the state difference of columns A and B exceeds REL")
    ap.add_argument("--json", action="store_true", help="one JSON object instead of the table")
    a = ap.parse_args(argv)
    bounds = []
    for b in a.bound:
        try:
            pair, rel = b.split("=")
            x, y = pair.split("-")
            bounds.append((x, y, float(rel)))
        except ValueError:
            raise ToolError(f"--bound {b!r}: expected A-B=REL, e.g. mujoco-pinocchio=1e-6")
    divisors = []
    if a.ode_divisors is not None:
        try:
            divisors = [int(k) for k in a.ode_divisors.split(",")]
        except ValueError:
            divisors = [0]
        if not divisors or any(k < 2 for k in divisors) or divisors != sorted(set(divisors)):
            raise ToolError(f"--ode-divisors {a.ode_divisors!r}: expected increasing whole numbers above 1, e.g. 4,16,64")
    run = Run(a.log, a.duration, a.physics_step)
    cols = {}
    versions = {}
    walls = {}
    for name in ("ode", "mujoco"):
        versions[name], q, qd, walls[name] = engine_run(run, name)
        cols[name] = (q, qd)
    if a.ode_erp is not None:
        versions["ode_erp"], q, qd, _ = engine_run(run, "ode", a.ode_erp)
        versions["ode_erp"] += f", ERP {a.ode_erp:g}"
        cols["ode_erp"] = (q, qd)
    fine = {}
    for k in divisors:
        versions[f"ode/{k}"], q, qd, wall = engine_run(run, "ode", physics_step=run.physics_step / k)
        versions[f"ode/{k}"] += f", physics step {run.physics_step / k * 1e3:g} ms"
        cols[f"ode/{k}"] = (q, qd)
        fine[k] = (q, qd, wall)
    if not a.no_pinocchio:
        versions["pinocchio"], q, qd = pinocchio_run(run)
        cols["pinocchio"] = (q, qd)
    versions["model"], q, qd = model_run(run)
    cols["model"] = (q, qd)
    if a.perturb:
        _, q, qd = model_run(run, a.perturb)
        versions["model+"] = f"hdrac model, RK4, start q + {a.perturb:g} rad"
        cols["model+"] = (q, qd)
    cols["log"] = (run.q_log, run.qd_log)
    log_upto = run.periods if run.kick_period is None else run.kick_period
    names = list(cols)
    for x, y, _ in bounds:
        for c in (x, y):
            if c not in cols:
                raise ToolError(f"--bound: no column {c!r} (columns: {', '.join(names)})")
    ref = "pinocchio" if "pinocchio" in cols else "model"
    pairs = {}
    for i, x in enumerate(names):
        for y in names[i + 1:]:
            upto = log_upto if "log" in (x, y) else run.periods
            pairs[f"{x}-{y}"] = differences(cols[x], cols[y], cols[ref], upto)
    report = {"log": a.log, "urdf": os.path.relpath(run.urdf, REPO_ROOT), "periods": run.periods,
              "seconds": run.periods * run.period, "period_s": run.period, "physics_step_s": run.physics_step,
              "engines": versions, "payload_kg": run.payload, "log_compared_periods": log_upto,
              "log_mismatch": run.mismatch, "pairs": pairs,
              "scale": {"q_rad": float(np.abs(cols[ref][0]).max()), "qd_rad_s": float(np.abs(cols[ref][1]).max())}}
    if divisors:
        report["ode_convergence"] = convergence(run, (*cols["ode"], walls["ode"]), cols[ref], divisors, fine)
        report["ode_convergence"]["reference"] = ref
    failed = []
    for x, y, rel in bounds:
        d = pairs.get(f"{x}-{y}") or pairs[f"{y}-{x}"]
        if not d["state"] <= rel:
            failed.append(f"{x}-{y}: state difference {d['state']:.3g} > {rel:g}")
    report["bounds"] = [{"pair": f"{x}-{y}", "bound": rel} for x, y, rel in bounds]
    report["failed"] = failed
    if a.json:
        print(json.dumps(report, indent=1))
    else:
        print(f"{a.log}: {report['urdf']}, {run.periods} periods of {run.period * 1e3:g} ms "
              f"({report['seconds']:.3f} s), physics step {run.physics_step * 1e3:g} ms, torque held per period")
        for k, v in versions.items():
            print(f"  {k}: {v}")
        if run.payload:
            print(f"  payload: {run.payload:g} kg at the tool point (the run's plant.mismatch.payload), in every column")
        print(f"  scale ({ref}): max |q| {report['scale']['q_rad']:.4g} rad, max |q̇| "
              f"{report['scale']['qd_rad_s']:.4g} rad/s")
        if run.mismatch:
            print(f"  log: the run's plant added {', '.join(run.mismatch)}, which the open-loop runs leave out")
        if log_upto < run.periods:
            print(f"  log: compared up to period {log_upto} (the disturbance kick is in the log, not in the torques)")
        print(f"  {'pair':<20} {'q rel':>10} {'q̇ rel':>10} {'state rel':>10} {'max |Δq| rad':>13} {'max |Δq̇| rad/s':>15}")
        for k, d in pairs.items():
            print(f"  {k:<20} {d['q']:10.3g} {d['qd']:10.3g} {d['state']:10.3g} {d['q_abs_rad']:13.3g} "
                  f"{d['qd_abs_rad_s']:15.3g}")
        if divisors:
            c = report["ode_convergence"]
            print(f"  ODE's convergence against {ref} (at {run.physics_step * 1e3:g} ms):")
            print(f"  {'physics step ms':>16} {'state rel':>10} {'order':>6} {'wall s per sim s':>17}")
            for r in c["steps"]:
                order = "" if r.get("order") is None else f"{r['order']:.3f}"
                print(f"  {r['physics_step_s'] * 1e3:16.6g} {r['state']:10.3g} {order:>6} {r['wall_per_sim_s']:17.3g}")
            print(f"  the two finest steps extrapolated to h = 0 at first order (Richardson): state rel "
                  f"{c['first_order_extrapolation_state']:.3g}")
            if "target_step_s" in c:
                print(f"  a difference of {c['target']:g} at the last order: physics step {c['target_step_s'] * 1e3:.3g} ms, "
                      f"{c['target_wall_per_sim_s']:.3g} wall s per simulated s")
        for f in failed:
            print(f"  bound exceeded: {f}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
