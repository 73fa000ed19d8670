"""PNG figures of one or several logs (overlaid): the paper's Figures 5-10 and the run's diagnostics."""
import os

import numpy as np

from .logread import Thinning, lookup
from .metrics import N0_CIRCLE_RADIUS_M, TOUCH_ENTER_M
from .paths import ToolError, import_types
from .robot import log_limits

FIGURES = ("xy_path", "position_error", "wrist_joints", "singularity", "torques", "limits")
LIMIT_JOINTS = 16   # joints the "which joint bound the pull" panel tells apart
MAX_TARGETS = 10000  # distinct targets a thinned log remembers for the x-y figure
# read_log(thin=thinning(N)) keeps these whole: the timing figure's histograms need every sample
KEEP_WHOLE = {"timing": ["compute_ns", "latency_ns", "lateness_ns"],
              "status": ["compute_ns", "latency_ns", "lateness_ns", "recv"]}


def _pyplot():
    import matplotlib
    if os.environ.get("MPLBACKEND") is None:
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def labels(logs):
    """One label per log from its HDRAC_CONFIG: "scheme / damping", plus what else tells the logs apart."""
    descs = [log.describe() for log in logs]
    keys = ["scheme", "damping"]
    for extra in ("variant", "task", "name", "mode", "actuators", "limits"):
        if len({d[extra] for d in descs}) > 1:
            keys.append(extra)
    def part(d, k):
        return {"actuators": f"{d[k]} actuators", "limits": f"limits {d[k]}"}.get(k, str(d[k]))
    out = [" / ".join(part(d, k) for k in keys if d[k] is not None) or log.label
           for d, log in zip(descs, logs)]
    if len(set(out)) < len(out):
        out = [f"{lab} ({log.label})" for lab, log in zip(out, logs)]
    return out


def _finish(fig, path, plt):
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _need_status(logs, what):
    missing = [log.label for log in logs if not log.has("status")]
    if missing:
        raise ToolError(f"{what}: no HDRAC_STATUS in {', '.join(missing)}")


def _follows_path(log):
    return lookup(log.config("controller") or {}, "trajectory.kind") not in (None, "none")


def _moving_setpoint(log, table=None):
    """The logged set-point x_d (n, 3) of a run whose controller follows a trajectory, else None."""
    if not _follows_path(log):
        return None
    status = log.status if table is None else table
    return status["desired_position"] if "desired_position" in status else status["target_position"]


def _cached(log, key, make):
    cache = log.__dict__.setdefault("_plot_cache", {})
    if key not in cache:
        cache[key] = make()
    return cache[key]


def derive(log, table, cols):
    """The plotted series that are not a column of the log, from whole rows: computed on the whole table of
    an unthinned log, and on each chunk of a thinned one before it is reduced (Thinning.derive), so that
    their extremes are the true ones."""
    from .metrics import project_reachable, puma_reach
    out = {}
    if table == "status":
        xd = _moving_setpoint(log, cols)
        if xd is not None and "wrist_center" in cols and "ee_position" in cols:
            out["_track_tool"] = np.linalg.norm(xd - cols["ee_position"], axis=1)
            out["_track_wc"] = np.linalg.norm(xd - cols["wrist_center"], axis=1)
            reach = _cached(log, "reach", lambda: puma_reach(log))
            if reach is not None:
                p, where = project_reachable(xd, *reach)
                out["_proj_wc"] = np.linalg.norm(cols["wrist_center"] - p, axis=1)
                out["_out_of_reach"] = where != 0
        if "rho" in cols and "rho_N" in cols:
            out["_rho_differs"] = cols["rho_N"] != cols["rho"]
        if "limit_joint" in cols and "limit_kind" in cols and np.ndim(cols["limit_joint"]) == 2:
            joint, kind = cols["limit_joint"][:, 2], cols["limit_kind"][:, 2]
            S = import_types().controller_status_t
            hits = np.zeros((len(joint), 2, LIMIT_JOINTS), dtype=bool)
            for k, kd in enumerate((S.LIMIT_TORQUE, S.LIMIT_SPEED)):
                rows = np.flatnonzero((kind == kd) & (joint >= 0) & (joint < LIMIT_JOINTS))
                hits[rows, k, joint[rows]] = True
            out["_limit_hits"] = hits.reshape(len(joint), -1)
        if "target_position" in cols and table in log.__dict__.get("_thinning", ()):
            seen = log.__dict__.setdefault("_targets", {})
            if len(seen) < MAX_TARGETS:
                for tgt in np.unique(cols["target_position"][:, :2], axis=0):
                    seen[tuple(tgt)] = None
    elif table == "command" and "torque" in cols:
        effort = _cached(log, "effort", lambda: _limits(log, "effort"))
        if effort:
            out["_torque_share"] = _largest_share(cols["torque"], effort)
    elif table == "state" and "velocity" in cols:
        velocity = _cached(log, "velocity", lambda: _limits(log, "velocity"))
        if velocity:
            out["_speed_share"] = _largest_share(cols["velocity"], velocity)
    return out


MAX_POINTS = 20000   # plot's default --max-points: a series of at most this many samples is drawn unchanged


def thinning(points):
    """read_log's Thinning for write_plots: each series to a min/max envelope of at most about 2 * points
    points (so at most points samples come out unchanged)."""
    def derive_noting(log, table, cols):
        log.__dict__.setdefault("_thinning", set()).add(table)
        return derive(log, table, cols)
    def keep(log, table):   # what the timing figure needs, for a run not known to be in lockstep
        known = log.config("controller") or log.config("plant")
        return [] if known and log.describe()["mode"] == "lockstep" else KEEP_WHOLE.get(table, [])
    return Thinning(points, derive=derive_noting, keep=keep)


def _table(log, table):
    """A table with its derived series (derive)."""
    if table in log.thinned:
        return getattr(log, table)
    return _cached(log, "table:" + table, lambda: dict(getattr(log, table), **derive(log, table, getattr(log, table))))


def _status_targets(log):
    if "status" in log.thinned:
        return sorted(log.__dict__.get("_targets", {}))
    return [tuple(t) for t in np.unique(log.status["target_position"][:, :2], axis=0)]


def fig_path(logs, names, path, plt):
    """A trajectory's tracking: |x_d - x| over time and, for the PUMA's wrist centre, the projection error
    |x - P(x_d)| to the nearest reachable point (metrics.py), with the times x_d is out of reach shaded."""
    from .metrics import _controls_tool_point
    fig, axes = plt.subplots(2, 1, figsize=(8, 6.2), sharex=True)
    for i, (log, name) in enumerate(zip(logs, names)):
        if _moving_setpoint(log) is None:
            continue
        t = log.status_time()
        s = _table(log, "status")
        tool = _controls_tool_point(log.last_row("status"), log.describe())
        axes[0].plot(t, s["_track_tool" if tool else "_track_wc"] * 1e3, color=f"C{i}", label=name)
        if not tool and "_proj_wc" in s:
            where = s["_out_of_reach"]
            axes[1].plot(t, s["_proj_wc"] * 1e3, color=f"C{i}", label=name)
            if i == 0 and (where != 0).any():
                for ax in axes:
                    ax.fill_between(t, 0, 1, where=where != 0, color="0.85", transform=ax.get_xaxis_transform(),
                                    label="x_d out of reach" if ax is axes[0] else None)
    axes[0].set_ylabel("tracking error |x_d - x| (mm)")
    axes[0].set_title("Following the path")
    axes[1].set_ylabel("projection error |x - P(x_d)| (mm)")
    axes[-1].set_xlabel("time (s)")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    return _finish(fig, path, plt)


def _draw_xy(ax, logs, names, legend):
    a = np.linspace(0, 2 * np.pi, 1441)
    ax.plot(N0_CIRCLE_RADIUS_M * np.cos(a), N0_CIRCLE_RADIUS_M * np.sin(a), color="0.4", lw=1.2, ls="--",
            label=f"N = 0 circle (r = {N0_CIRCLE_RADIUS_M} m)")
    targets = set()
    drawn = set()
    for i, (log, name) in enumerate(zip(logs, names)):
        wc = log.status["wrist_center"]
        color = f"C{i}"
        ax.plot(wc[:, 0], wc[:, 1], color=color, lw=1.3, label=name)
        first, last = log.first_row("status"), log.last_row("status")
        ax.plot(first["wrist_center"][0, 0], first["wrist_center"][0, 1], "o", color=color, ms=7, mfc="none")
        ax.plot(last["wrist_center"][0, 0], last["wrist_center"][0, 1], "s", color=color, ms=5)
        xd = _moving_setpoint(log)
        if xd is not None:  # a trajectory: the desired path once (the logs share it or each draws its own)
            xd0, xd1 = _moving_setpoint(log, first)[0], _moving_setpoint(log, last)[0]
            key = ("path", xd0[0], xd0[1], xd1[0], xd1[1])
            if key not in drawn:
                drawn.add(key)
                ax.plot(xd[:, 0], xd[:, 1], color="k", lw=1.0, ls=":",
                        label="desired path x_d" if len(drawn) == 1 else None)
            targets.add(tuple(xd1[:2]))
            continue
        targets.update(_status_targets(log))
    for j, (x, y) in enumerate(sorted(targets)):
        ax.plot(x, y, "x", color="k", ms=10, mew=2, label="target" if j == 0 else None)
    ax.plot([], [], "o", color="0.3", mfc="none", label="start")
    ax.plot([], [], "s", color="0.3", label="end")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(True, alpha=0.3)
    if legend:
        ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8, borderaxespad=0)
    return targets


def fig_xy_path(logs, names, path, plt):
    """The paper's Figures 5 and 7: the whole circle, and a close-up of the paths near it."""
    fig, (a_all, a_zoom) = plt.subplots(1, 2, figsize=(13, 5.6))
    _draw_xy(a_all, logs, names, legend=False)
    a_all.set_aspect("equal", adjustable="datalim")
    a_all.set_title("Wrist-centre path, x-y plane (base frame)")
    targets = _draw_xy(a_zoom, logs, names, legend=True)
    pts = np.vstack([log.status["wrist_center"][:, :2] for log in logs] + [np.array(sorted(targets))])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    half = max(float((hi - lo).max()) / 2 * 1.15, 0.005)
    mid = (lo + hi) / 2
    a_zoom.set_xlim(mid[0] - half, mid[0] + half)
    a_zoom.set_ylim(mid[1] - half, mid[1] + half)
    a_zoom.set_aspect("equal", adjustable="box")
    a_zoom.set_title("Close-up of the paths")
    return _finish(fig, path, plt)


def fig_position_error(logs, names, path, plt):
    pose = any(log.describe()["task"] == "pose" for log in logs)
    rows = 3 if pose else 2
    fig, axes = plt.subplots(rows, 1, figsize=(8, 2.6 * rows + 0.6), sharex=True)
    for i, (log, name) in enumerate(zip(logs, names)):
        t = log.status_time()
        e = log.status["position_error"]
        axes[0].plot(t, e * 1e3, color=f"C{i}", label=name)
        axes[1].semilogy(t, np.maximum(e, 1e-9) * 1e3, color=f"C{i}", label=name)
        if pose:
            axes[2].plot(t, log.status["orientation_error"], color=f"C{i}", label=name)
    axes[0].set_ylabel("position error (mm)")
    axes[0].set_title("Position error of the controlled point")
    axes[1].axhline(1.0, color="0.5", ls=":", lw=1)
    axes[1].set_ylabel("position error (mm, log)")
    if pose:
        axes[2].set_ylabel("orientation error (rad)")
    axes[-1].set_xlabel("time (s)")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    return _finish(fig, path, plt)


def fig_wrist_joints(logs, names, path, plt):
    fig, axes = plt.subplots(3, 2, figsize=(11, 7.5), sharex=True)
    for i, (log, name) in enumerate(zip(logs, names)):
        t = log.state_time()
        for r, j in enumerate((3, 4, 5)):
            axes[r, 0].plot(t, log.state["position"][:, j], color=f"C{i}", label=name)
            axes[r, 1].plot(t, log.state["velocity"][:, j], color=f"C{i}", label=name)
    for r, j in enumerate((4, 5, 6)):
        axes[r, 0].set_ylabel(f"q{j} (rad)")
        axes[r, 1].set_ylabel(f"q̇{j} (rad/s)")
    axes[0, 0].set_title("Wrist joint angles q4, q5, q6")
    axes[0, 1].set_title("Wrist joint rates")
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    for ax in axes.flat:
        ax.grid(True, alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    return _finish(fig, path, plt)


def fig_singularity(logs, names, path, plt):
    fig, axes = plt.subplots(3, 2, figsize=(11, 8.5), sharex=True)
    (a_sv, a_m), (a_n, a_s5), (a_rho, a_rr) = axes
    for i, (log, name) in enumerate(zip(logs, names)):
        t = log.status_time()
        s = log.status
        c = f"C{i}"
        sv = s["singular_values"]
        for k in range(sv.shape[1]):
            if np.any(sv[:, k] > 0):
                a_sv.semilogy(t, np.maximum(sv[:, k], 1e-12), color=c, lw=1, alpha=0.5 + 0.5 * (k == 5),
                              label=name if k == 0 else None)
        a_m.plot(t, s["sing_M"], color=c, label=name)
        a_n.plot(t, s["sing_N"], color=c, label=name)
        a_s5.plot(t, s["sing_S5"], color=c, label=name)
        a_rho.plot(t, s["rho"], color=c, label=f"{name}: ρ")
        if np.any(_table(log, "status")["_rho_differs"]):
            a_rho.plot(t, s["rho_N"], color=c, ls="--", lw=0.9, label=f"{name}: ρ_N")
        a_rr.plot(t, s["rho_r"], color=c, label=name)
    for band in (-TOUCH_ENTER_M, TOUCH_ENTER_M):
        a_n.axhline(band, color="0.6", ls=":", lw=0.8)
    a_sv.set_ylabel("singular values (task units)")
    a_sv.set_title("Singular values of the task Jacobian")
    a_m.set_ylabel("M (m²)")
    a_m.set_title("Singularity parameter M (eq. 40)")
    a_n.set_ylabel("N (m)")
    a_n.set_title("Singularity parameter N (eq. 41); dotted: touch band")
    a_s5.set_ylabel("S5 = sin q5 (1)")
    a_s5.set_title("Singularity parameter S5 (eq. 42)")
    a_rho.set_ylabel("ρ (task units)")
    a_rho.set_title("Damping factor ρ")
    a_rr.set_ylabel("ρ_r (1/s)")
    a_rr.set_title("Velocity-damping rate ρ_r (eq. 29)")
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    for ax in axes.flat:
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    return _finish(fig, path, plt)


def _limits(log, key):
    try:
        return [j[key] for j in log_limits(log)]
    except ToolError:
        return []


def _largest_share(values, limits):
    """Per row, max_i |values_i| / limits_i over the joints both cover."""
    a = np.abs(values)
    k = min(a.shape[1], len(limits))
    return (a[:, :k] / np.array(limits[:k])[None, :]).max(axis=1)


def fig_torques(logs, names, path, plt):
    """Each joint's commanded torque (applied, without commands), with the URDF's ±effort."""
    n = max((log.state["torque_applied"].shape[1] for log in logs), default=6)
    rows = (n + 1) // 2
    fig, axes = plt.subplots(rows, 2, figsize=(11, 2.6 * rows + 0.2), sharex=True, squeeze=False)
    efforts = {}
    for i, (log, name) in enumerate(zip(logs, names)):
        if log.has("command"):
            t, tau, what = log.command_time(), log.command["torque"], "commanded"
        else:
            t, tau, what = log.state_time(), log.state["torque_applied"], "applied"
        for j in range(min(n, tau.shape[1])):
            axes.flat[j].plot(t, tau[:, j], color=f"C{i}", lw=1, label=f"{name} ({what})")
        for j, e in enumerate(_limits(log, "effort")):
            efforts.setdefault(j, set()).add(e)
    for j, ax in enumerate(axes.flat):
        if j >= n:
            ax.set_visible(False)
            continue
        ax.set_ylabel(f"τ{j + 1} (N·m)")
        ax.set_title(f"Joint {j + 1} torque")
        for e in sorted(efforts.get(j, ())):
            if e > 0:
                # the paper's ideal actuators may ask far beyond it: keep the line, not the scale, in view
                ax.axhline(e, color="k", ls="--", lw=0.9, label="± effort (URDF)" if j == 0 else None)
                ax.axhline(-e, color="k", ls="--", lw=0.9)
        ax.grid(True, alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    axes.flat[0].legend(fontsize=7)
    return _finish(fig, path, plt)


LEVELS = ("hold", "brake", "pull")


def fig_limits(logs, names, path, plt):
    """The limit-aware law at work: the factor of each part of q̈* (1 = unscaled), and each joint's speed and
    torque as a share of its limit."""
    fig, axes = plt.subplots(3, 2, figsize=(12, 8.5), sharex=True)
    (a_hold, a_brake), (a_pull, a_which), (a_tau, a_qd) = axes
    S = import_types().controller_status_t
    kinds = {S.LIMIT_TORQUE: "torque", S.LIMIT_SPEED: "speed"}
    for i, (log, name) in enumerate(zip(logs, names)):
        c = f"C{i}"
        t = log.status_time()
        sc = log.status.get("limit_scale")
        if sc is not None and len(sc):
            for ax, k in ((a_hold, 0), (a_brake, 1), (a_pull, 2)):
                ax.plot(t, sc[:, k], color=c, lw=1, label=name)
            hits = _table(log, "status")["_limit_hits"].reshape(len(t), 2, LIMIT_JOINTS)
            for k, (kd, marker) in enumerate(((S.LIMIT_TORQUE, "o"), (S.LIMIT_SPEED, "^"))):
                if not hits[:, k].any():
                    continue
                # the points of every joint in one line, in time order, as one call drew them
                rows, joints = np.nonzero(hits[:, k])
                order = np.lexsort((joints, rows))
                a_which.plot(t[rows[order]], joints[order], marker, color=c, ms=3, ls="none",
                             label=f"{name}: {kinds[kd]} limit")
        command, state = _table(log, "command"), _table(log, "state")
        if log.has("command") and "_torque_share" in command:
            a_tau.semilogy(log.command_time(), np.maximum(command["_torque_share"], 1e-6), color=c, lw=1, label=name)
        if log.has("state") and "_speed_share" in state:
            a_qd.plot(log.state_time(), state["_speed_share"], color=c, lw=1, label=name)
    for ax, k in ((a_hold, 0), (a_brake, 1), (a_pull, 2)):
        ax.set_ylim(-0.05, 1.05)
        ax.set_ylabel(f"s{k + 1}")
        ax.set_title(f"Factor of the {LEVELS[k]} part of q̈* (controller.limits: scale)")
    a_which.set_ylabel("joint")
    a_which.set_title("Which joint's limit bound the pull")
    a_tau.axhline(1.0, color="k", ls="--", lw=0.9)
    a_tau.set_ylabel("max_i |τ_i| / effort_i")
    a_tau.set_title("Largest commanded torque over its effort")
    a_qd.axhline(1.0, color="k", ls="--", lw=0.9)
    a_qd.set_ylabel("max_i |q̇_i| / velocity_i")
    a_qd.set_title("Largest joint speed over its limit")
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    for ax in axes.flat:
        ax.grid(True, alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
    return _finish(fig, path, plt)


def fig_timing(logs, names, path, plt):
    fig, (a_c, a_j, a_l) = plt.subplots(1, 3, figsize=(15, 4.4))
    overruns = []
    jitter_kinds = set()
    for i, (log, name) in enumerate(zip(logs, names)):
        table = "timing" if log.has("timing") else "status"
        src = {k: log.whole(table, k) for k in KEEP_WHOLE[table] if k in getattr(log, table)}
        a_c.hist(src["compute_ns"] * 1e-3, bins=60, histtype="step", color=f"C{i}", lw=1.3, label=name)
        if "latency_ns" in src and np.any(src["latency_ns"] != 0):
            # real time: the phase lock keeps this near controller.phase_lag + wake-up lateness + compute
            a_l.hist(src["latency_ns"] * 1e-3, bins=80, histtype="step", color=f"C{i}", lw=1.3, label=name)
        if "lateness_ns" in src and np.any(src["lateness_ns"] != 0):
            a_j.hist(src["lateness_ns"] * 1e-3, bins=80, histtype="step", color=f"C{i}", lw=1.3, label=name)
            jitter_kinds.add("wake-up lateness of the controller's tick (µs)")
        elif len(log.whole("status", "recv")) > 2:
            period = log.describe()["period"]
            dt = np.diff(log.whole("status", "recv")).astype(float)
            if period is None:
                period = float(np.median(dt)) * 1e-6
            a_j.hist(dt - period * 1e6, bins=80, histtype="step", color=f"C{i}", lw=1.3,
                     label=f"{name} (period {period * 1e3:g} ms)")
            jitter_kinds.add("status interval at the logger − period (µs)")
        counts = [int(t["overruns"].max()) for t in (log.status, log.timing) if len(t.get("overruns", ()))]
        overruns.append(f"{name}: {max(counts) if counts else 0}")
    a_c.set_xlabel("compute time per tick (µs)")
    a_c.set_ylabel("ticks (count)")
    a_c.set_title("Controller compute time")
    a_c.set_yscale("log")
    a_j.set_xlabel("\n".join(sorted(jitter_kinds)) or "period jitter (µs)")
    a_j.set_ylabel("ticks (count)")
    a_j.set_title("Period jitter; overruns: " + ", ".join(overruns), fontsize=9)
    a_j.set_yscale("log")
    a_l.set_xlabel("state arrival → command and status published (µs)")
    a_l.set_ylabel("ticks (count)")
    a_l.set_title("State age at the answer (real time: phase lag + lateness + compute)", fontsize=9)
    a_l.set_yscale("log")
    for ax in (a_c, a_j, a_l):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    return _finish(fig, path, plt)


def write_plots(logs, out_dir):
    """Writes the figures of the logs (overlaid) into out_dir; returns the paths written."""
    _need_status(logs, "plot")
    missing_state = [log.label for log in logs if not log.has("state")]
    if missing_state:
        raise ToolError(f"plot: no HDRAC_STATE in {', '.join(missing_state)}")
    plt = _pyplot()
    os.makedirs(out_dir, exist_ok=True)
    names = labels(logs)
    makers = [("xy_path", fig_xy_path), ("position_error", fig_position_error),
              ("wrist_joints", fig_wrist_joints), ("singularity", fig_singularity), ("torques", fig_torques),
              ("limits", fig_limits)]
    if any(_moving_setpoint(log) is not None for log in logs):
        makers.append(("path", fig_path))
    paths = [make(logs, names, os.path.join(out_dir, f"{key}.png"), plt) for key, make in makers]
    realtime = [i for i, log in enumerate(logs) if log.describe()["mode"] == "realtime"]
    if realtime:
        paths.append(fig_timing([logs[i] for i in realtime], [names[i] for i in realtime],
                                os.path.join(out_dir, "timing.png"), plt))
    return paths
