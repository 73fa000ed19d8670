"""The figures of one run, from its log, as one JSON-ready dict.

Definitions (times in s from the log's first HDRAC_STATE or HDRAC_STATUS, i.e. simulation time in lockstep).
The window ends at the scenario's duration as the controller's HDRAC_CONFIG states it (the launcher stops a
run a few periods after it), or at the end of the log when no configuration says; compute(until=...) sets it.
- final_error_m: position_error of the last HDRAC_STATUS (the controlled point: wrist centre in the position
  task, tool point in the pose task); final_orientation_error_rad likewise.
- min_error_m, max_error_m: the smallest and largest position_error over the window.
- time_to_1mm_s: the first status time from which position_error stays below 1 mm to the end of the log
  (null if the last sample is not below); first_within_1mm_s: the first time it is below at all.
- departure_1mm_s: the first time the controlled point is more than 1 mm from where it was at the first
  status (example 5: the delay in leaving the singular point).
- boundary_touches: entries into the band around the N = 0 circle, counted on sing_N with hysteresis: an
  entry when |N| < touch_enter_m (or N changes sign between two samples), the band is left only when
  |N| > touch_exit_m. Defaults 5 mm and 10 mm. A run that starts in the band has not touched it: only a
  later return, once it has left, counts. In wrist-centre terms |N| = sqrt(r_xy^2 - (d2 - d3)^2), so
  |N| = 5 mm is r_xy within 0.08 mm of the circle's radius d2 - d3 = 0.1501 m.
- final_distance_to_nearest_boundary_point_m (position task, target inside the circle): from the final wrist
  centre to the point of the N = 0 cylinder r_xy = d2 - d3 nearest the target (same z, same azimuth).
- joint_speed_rms_last_1s_rad_s: sqrt(mean over the HDRAC_STATE samples in (t_end - 1 s, t_end] of
  |qdot|^2), |qdot| the Euclidean norm over the robot's joints (6 or 7).
- rejected: inputs rejected, controller plus plant: the largest `rejected` in HDRAC_STATUS (cumulative) plus
  the last `rejected` of HDRAC_PLANT_STATUS when the log has it (rejected_by splits them);
  plant_rejected_command_states counts states flagged FLAG_CMD_REJECTED; controller_rejected_by_reason: the
  largest of each rejected_* counter of HDRAC_STATUS (the state gate's reasons, docs/reliability.md).
- overruns: missed control periods, the largest `overruns` in HDRAC_STATUS or HDRAC_TIMING (cumulative).
- compute_ns, latency_ns, lateness_ns: p50/p99 (numpy's linear interpolation)/max/mean over the ticks,
  from HDRAC_TIMING when the log has it, else compute_ns from HDRAC_STATUS.
- Limits (the URDF's effort and velocity of the robot the log's HDRAC_CONFIG names): commands_clipped, the
  plant's count of commands it clipped at an effort (last HDRAC_PLANT_STATUS); peak_torque_over_effort, per
  joint max |tau_commanded| / effort over HDRAC_COMMAND; peak_applied_torque_over_effort, the same of the
  states' torque_applied; peak_speed_over_velocity, per joint max |qdot| / velocity over HDRAC_STATE;
  limit_scale_min: per level (hold, brake, pull) the smallest factor of the limit-aware law in
  HDRAC_STATUS, limit_scaled_ticks the statuses with any factor below 1, limit_infeasible_ticks those
  flagged LIMIT_INFEASIBLE. Position limits: enforce_position_limits, position_limits (the plant's stops,
  the controller's bound); joint_limit_hits, the plant's count of entries into a joint stop, and
  joint_limit_hits_per_joint (last HDRAC_PLANT_STATUS; null without one, 0 in a log older than the stops); position_range_used, per
  joint max |q - (lower + upper)/2| / ((upper - lower)/2) over HDRAC_STATE (1 on a limit, above 1 beyond
  it; null for a joint without limits), position_range_used_max its largest {fraction, joint}.
- path (a run whose controller configuration has a `trajectory:`): the set-point x_d is the status's
  desired_position (target_position in older logs). tracking_error_max_m, tracking_error_rms_m: of
  |x_d - x| over the window (x the controlled point); in the pose task orientation_tracking_error_max_rad,
  _rms_rad, _max_s: of the angle from the tool orientation to R_d (desired_orientation; target_orientation
  in older logs). For the PUMA's wrist centre (position task), P(x_d)
  is the nearest reachable point to x_d, in closed form: the radial projection onto the cylinder
  r_xy = d2 - d3 from inside it, onto the reach sphere of radius sqrt((b3 + L4)^2 + (d2 - d3)^2),
  L4 = sqrt(b4^2 + d4^2), from outside it (to the rim where the two meet when that ray falls inside the
  cylinder), else x_d itself. projection_error_max_m / _rms_m: of |x - P(x_d)|
  overall; *_out_of_reach_*: over the statuses whose x_d is out of reach, and *_after_touch_*: those from
  the first touch of the boundary x_d is beyond on. out_of_reach_s: [first, last] time x_d is out of reach.
  sphere_touches: entries of the wrist centre into the band R - |x| < 0.0833 mm (the radial depth of the
  cylinder's |N| = 5 mm band), left only beyond 0.333 mm (as |N| = 10 mm), or a sign change of M (a start
  in the band is no entry, as for boundary_touches); first_touch_s: the first status in the band;
  max_off_boundary_m: while x_d is out of reach and after the first touch, the largest distance of x from
  that boundary (the cylinder r_xy - (d2 - d3), the sphere R - |x|); recovery_1mm_s: from the last
  out-of-reach status to the time the tracking error stays below 1 mm (null: never); diverged_s: the first
  time a joint speed exceeds 50 rad/s, the controller flags FAULT_CORE_ERROR or the plant FLAG_FAULT, or,
  when the states stop before the window ends, the last state (null: none of these).
"""
import math
import sys

import numpy as np

from . import logread
from .logread import lookup
from .paths import ToolError, import_types
from .robot import log_limits

# Radius of the N = 0 circle about the z-axis: d2 - d3 of Figure 3 (0.2435 - 0.0934 m).
N0_CIRCLE_RADIUS_M = 0.1501

TOUCH_ENTER_M = 0.005
TOUCH_EXIT_M = 0.010
SETTLE_M = 0.001
LAST_WINDOW_S = 1.0
DIVERGED_RAD_S = 50.0


def band_entries(depth, crossed, enter, exit_, count=0, inside=None):
    """Entries into a band with hysteresis, carried across chunks: (count, inside). A sample is in the band
    when depth < enter or crossed (the sign change since the sample before), and stays in until depth > exit_.
    A touch is an entry from outside: a series that starts in the band (inside None: no sample before)
    counts it only when it leaves and comes back."""
    for d, x in zip(depth, crossed):
        hit = d < enter or x
        if inside is None:
            inside = bool(hit)
        elif not inside and hit:
            count += 1
            inside = True
        if inside and d > exit_:
            inside = False
    return count, inside


def n_crossings(n_values, prev=None):
    """Per sample of sing_N, whether it changed sign (neither value 0) since the sample before (prev: the
    last of an earlier chunk)."""
    n = np.asarray(n_values, dtype=float)
    before = np.r_[[prev if prev is not None else 0.0], n[:-1]]
    return (np.sign(n) != np.sign(before)) & (n != 0) & (before != 0)


def count_touches(n_values, enter=TOUCH_ENTER_M, exit_=TOUCH_EXIT_M):
    return band_entries(np.abs(n_values), n_crossings(n_values), enter, exit_)[0]


def sign_changes(values):
    s = np.sign(np.asarray(values, dtype=float))
    s = s[s != 0]
    return int(np.count_nonzero(s[1:] != s[:-1]))


def settle_time(t, err, threshold=SETTLE_M):
    """First time from which err stays < threshold to the end; None if the last sample is not below."""
    below = np.asarray(err) < threshold
    if len(below) == 0 or not below[-1]:
        return None
    above = np.nonzero(~below)[0]
    i = above[-1] + 1 if len(above) else 0
    return float(t[i])


def _percentiles(values):
    v = np.asarray(values, dtype=float)
    if len(v) == 0:
        return None
    return {"p50": float(np.percentile(v, 50)), "p99": float(np.percentile(v, 99)),
            "max": float(v.max()), "mean": float(v.mean())}


STATUS_STRINGS = ("scheme", "variant", "damping", "task", "limits")  # Log.status_strings


def columns_used():
    """{table: columns} this module reads (each field whose quoted name appears in its source, and what
    logread.Log itself reads), for read_log(columns=...): the rest of a long log's columns are never kept.
    The plant's status is kept whole (its last row is reported)."""
    import inspect
    src = inspect.getsource(sys.modules[__name__])
    types = import_types()
    out = {}
    for name, table in logread.TABLES.items():
        cls = getattr(types, logread.CHANNEL_TYPES[name], None)
        if cls is None or table == "plant_status":
            continue
        out[table] = {f for f in cls.__slots__ if f'"{f}"' in src}
    out["status"] |= set(STATUS_STRINGS)
    out["status"] |= {f for f in getattr(types, logread.CHANNEL_TYPES[logread.channels.STATUS]).__slots__
                      if f.startswith("rejected_")}   # the admission counters by reason
    return out


def _cut(table, t, until):
    if until is None:
        return table, t
    keep = t <= until + 1e-12
    if keep.all():  # the usual case: no copy of the columns
        return table, t
    return {k: v[keep] for k, v in table.items()}, t[keep]


def config_duration(log):
    ctl = log.config("controller")
    return _duration(ctl) if ctl is not None else None


def _duration(ctl):
    """The duration a controller's configuration (its parsed HDRAC_CONFIG) states, or None."""
    dur = lookup(ctl, "duration")
    return float(dur) if isinstance(dur, (int, float)) and not isinstance(dur, bool) and dur > 0 else None


def _abs_peak(values):
    """Per joint, the largest |value| over the rows, or None."""
    if values is None or not len(values):
        return None
    return np.abs(np.asarray(values, dtype=float)).max(axis=0)


def _peak_over(peak, limits):
    """Per joint, peak / limit (None where the limit is unbounded), or None."""
    if peak is None or not limits:
        return None
    return [float(p / lim) if lim is not None and 0 < lim < math.inf else None for p, lim in zip(peak, limits)]


def _range_used(q_max, q_min, chain):
    """Per joint, max |q - centre| / half-range over the states (1: on a limit, above 1: beyond it), from each
    joint's extremes (q - centre is monotonic in q, so its largest |.| is at one of them); None for a joint
    without finite lower < upper (continuous)."""
    if q_max is None or not chain:
        return None
    out = []
    for i, j in enumerate(chain[: len(q_max)]):
        lo, hi = j["lower"], j["upper"]
        if j.get("type") == "continuous" or not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            out.append(None)
            continue
        out.append(float(np.max(np.abs(np.array([q_max[i], q_min[i]]) - 0.5 * (lo + hi)))) / (0.5 * (hi - lo)))
    return out


def limit_figures(log, out, peaks, q_extremes, scale):
    """The limits' figures, from what the rows reduce to (the tables here, metrics_stream's accumulators as it
    reads): peaks = per-joint max |commanded torque|, |applied torque|, |velocity| (each None when absent);
    q_extremes = (per-joint max q, min q) or None; scale = (per-joint min limit_scale, scaled ticks,
    infeasible ticks) or None."""
    try:
        chain = log_limits(log)
    except ToolError as e:
        out["limits_error"] = str(e)
        chain = []
    # a joint the URDF gives no effort or velocity is unbounded (+inf in the model): None here, valid JSON
    effort = [j["effort"] if math.isfinite(j["effort"]) else None for j in chain]
    velocity = [j["velocity"] if math.isfinite(j["velocity"]) else None for j in chain]
    out["effort_limits_Nm"] = effort
    out["velocity_limits_rad_s"] = velocity
    out["limits"] = lookup(log.config("controller") or {}, "controller.limits") or (
        log.status_strings.get("limits") or "ignore")
    out["enforce_torque_limits"] = bool(lookup(log.config("plant") or {}, "plant.enforce_torque_limits"))
    out["commands_clipped"] = int(out.get("plant_status", {}).get("clipped", 0))
    tau_peak, applied_peak, speed_peak = peaks
    out["peak_torque_over_effort"] = _peak_over(tau_peak, effort)
    out["peak_applied_torque_over_effort"] = _peak_over(applied_peak, effort)
    out["peak_speed_over_velocity"] = _peak_over(speed_peak, velocity)
    out["enforce_position_limits"] = bool(lookup(log.config("plant") or {}, "plant.enforce_position_limits"))
    out["position_limits"] = bool(lookup(log.config("controller") or {}, "controller.position_limits"))
    ps = out.get("plant_status", {})
    hits = ps.get("joint_limit_hits")
    out["joint_limit_hits"] = int(ps["limit_hits"]) if "limit_hits" in ps else None
    out["joint_limit_hits_per_joint"] = [int(h) for h in hits[:len(chain)]] if hits is not None else None
    out["position_range_used"] = _range_used(*q_extremes, chain) if q_extremes is not None else None
    peak = [(f, i + 1) for i, f in enumerate(out["position_range_used"] or []) if f is not None]
    best = max(peak) if peak else None
    out["position_range_used_max"] = {"fraction": best[0], "joint": best[1]} if best else None
    if scale is not None:
        out["limit_scale_min"] = [float(x) for x in scale[0]]
        out["limit_scaled_ticks"], out["limit_infeasible_ticks"] = scale[1], scale[2]


def _limit_figures(log, out, st, cm, ss):
    q = st.get("position") if st else None
    scale = None
    if ss and "limit_scale" in ss and len(ss["limit_scale"]):
        sc = ss["limit_scale"]
        scale = (sc.min(axis=0), int(np.count_nonzero((sc < 1.0).any(axis=1))),
                 int(np.count_nonzero(ss["limit_flags"] & import_types().controller_status_t.LIMIT_INFEASIBLE)))
    limit_figures(log, out, (_abs_peak(cm.get("torque") if cm else None),
                             _abs_peak(st.get("torque_applied") if st else None),
                             _abs_peak(st.get("velocity") if st else None)),
                  (q.max(axis=0), q.min(axis=0)) if q is not None and len(q) else None, scale)


def _controls_tool_point(ss, desc):
    """The controlled point is the tool point in the pose task, and in the position task of an arm without a
    spherical wrist (the controller moves the PUMA's wrist centre): the one whose distance to the target is
    the last status's position_error."""
    if desc["task"] == "pose":
        return True
    target, err = ss["target_position"][-1], ss["position_error"][-1]
    return (abs(np.linalg.norm(target - ss["ee_position"][-1]) - err)
            < abs(np.linalg.norm(target - ss["wrist_center"][-1]) - err))


def puma_reach(log):
    """(cylinder radius d2 - d3, reach-sphere radius) of the PUMA a log ran, or None for another arm."""
    from . import robotmodel
    from .robot import urdf_path
    try:
        g = robotmodel.RobotModel.load(urdf_path(log.config("controller") or {})).puma
    except ToolError:
        return None
    if not g:
        return None
    r_cyl = g["d2"] - g["d3"]
    return r_cyl, float(np.hypot(g["b3"] + np.hypot(g["b4"], g["d4"]), r_cyl))


def project_reachable(xd, r_cyl, r_sph):
    """P(x_d) per row, and which rows are out of reach (0: reachable, 1: inside the cylinder, 2: beyond the
    sphere)."""
    xd = np.asarray(xd, dtype=float)
    p = xd.copy()
    where = np.zeros(len(xd), dtype=int)
    norm = np.linalg.norm(xd, axis=1)
    out = norm > r_sph
    p[out] = xd[out] * (r_sph / norm[out])[:, None]
    where[out] = 2
    rxy = np.hypot(p[:, 0], p[:, 1])
    inside = rxy < r_cyl
    # radially out to the cylinder (on the axis: along +x); a point beyond the sphere whose ray meets the
    # cylinder goes to the circle where the two meet, at its azimuth
    scale = r_cyl / np.where(rxy > 0, rxy, 1.0)
    p[inside, 0] = np.where(rxy[inside] > 0, p[inside, 0] * scale[inside], r_cyl)
    p[inside, 1] = np.where(rxy[inside] > 0, p[inside, 1] * scale[inside], 0.0)
    rim = inside & out
    p[rim, 2] = np.sign(xd[rim, 2]) * np.sqrt(r_sph ** 2 - r_cyl ** 2)
    where[inside & ~out] = 1
    return p, where


def _first_true(mask):
    i = np.flatnonzero(mask)
    return int(i[0]) if len(i) else None


def _stats(v):
    v = np.asarray(v, dtype=float)
    return (float(v.max()), float(np.sqrt(np.mean(v ** 2)))) if len(v) else (None, None)


def orientation_errors(ss):
    """Per status the angle from the tool orientation to the desired one R_d (desired_orientation; in older
    logs target_orientation, the only one then), rad: 4 asin(|q_d - s q| / 2), s the sign nearer q_d."""
    qd = ss["desired_orientation"] if "desired_orientation" in ss else ss["target_orientation"]
    q = ss["ee_orientation"]
    qd = qd / np.linalg.norm(qd, axis=1, keepdims=True)
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    sign = np.where(np.sum(qd * q, axis=1) < 0, -1.0, 1.0)[:, None]
    return 4.0 * np.arcsin(np.clip(np.linalg.norm(qd - sign * q, axis=1) / 2.0, 0.0, 1.0))


def path_figures(log, ss, ss_t, st, st_t, until, desc):
    out = {}
    xd = ss["desired_position"] if "desired_position" in ss else ss["target_position"]
    x = ss["ee_position"] if _controls_tool_point(ss, desc) else ss["wrist_center"]
    e = np.linalg.norm(xd - x, axis=1)
    out["tracking_error_max_m"], out["tracking_error_rms_m"] = _stats(e)
    out["tracking_error_max_s"] = float(ss_t[int(np.argmax(e))]) if len(e) else None
    if desc["task"] == "pose":
        th = orientation_errors(ss)
        out["orientation_tracking_error_max_rad"], out["orientation_tracking_error_rms_rad"] = _stats(th)
        out["orientation_tracking_error_max_s"] = float(ss_t[int(np.argmax(th))]) if len(th) else None
    if len(st_t):
        speed = np.abs(st["velocity"]).max(axis=1)
        flagged = (st["flags"] & import_types().joint_state_t.FLAG_FAULT) != 0
        bad = np.nonzero((speed > DIVERGED_RAD_S) | flagged)[0]
        times = [float(st_t[bad[0]])] if len(bad) else []
        core_error = import_types().controller_status_t.FAULT_CORE_ERROR
        faulted = np.nonzero(ss["faults"] & core_error)[0]  # (a stale state is the host's, not the law's)
        if len(faulted):
            times.append(float(ss_t[faulted[0]]))
        if until is not None and st_t[-1] < until - 0.05:
            times.append(float(st_t[-1]))
        out["diverged_s"] = min(times) if times else None
    reach = puma_reach(log) if desc["task"] != "pose" else None
    if reach is None or _controls_tool_point(ss, desc):
        return out
    r_cyl, r_sph = reach
    out["reach_cylinder_radius_m"], out["reach_sphere_radius_m"] = float(r_cyl), r_sph
    p, where = project_reachable(xd, r_cyl, r_sph)
    pe = np.linalg.norm(x - p, axis=1)
    out["projection_error_max_m"], out["projection_error_rms_m"] = _stats(pe)
    away = where != 0
    out["out_of_reach_s"] = [float(ss_t[away][0]), float(ss_t[away][-1])] if away.any() else None
    out["out_of_reach_fraction"] = float(away.mean()) if len(away) else 0.0
    out["projection_error_out_of_reach_max_m"], out["projection_error_out_of_reach_rms_m"] = _stats(pe[away])
    rxy = np.hypot(x[:, 0], x[:, 1])
    off_sphere = r_sph - np.linalg.norm(x, axis=1)
    band = (np.sqrt(r_cyl ** 2 + TOUCH_ENTER_M ** 2) - r_cyl, np.sqrt(r_cyl ** 2 + TOUCH_EXIT_M ** 2) - r_cyl)
    out["sphere_touch_band_m"] = {"enter": float(band[0]), "exit": float(band[1])}
    m = ss["sing_M"]
    m_crossed = np.r_[False, m[1:] * m[:-1] < 0]
    out["sphere_touches"] = band_entries(off_sphere, m_crossed, band[0], band[1])[0]
    first_sphere = _first_true((off_sphere < band[0]) | m_crossed)
    n = ss["sing_N"]
    first_cyl = _first_true((np.abs(n) < TOUCH_ENTER_M) | np.r_[False, n[1:] * n[:-1] < 0])
    if away.any():
        kind = 2 if (where == 2).sum() >= (where == 1).sum() else 1
        first = first_sphere if kind == 2 else first_cyl
        off = off_sphere if kind == 2 else rxy - r_cyl
        out["out_of_reach_boundary"] = "sphere" if kind == 2 else "cylinder"
        out["first_touch_s"] = float(ss_t[first]) if first is not None else None
        after = away & (np.arange(len(away)) >= (first if first is not None else len(away)))
        out["projection_error_after_touch_max_m"], out["projection_error_after_touch_rms_m"] = _stats(pe[after])
        out["max_off_boundary_m"] = float(np.abs(off[after]).max()) if after.any() else None
        last_away = np.nonzero(away)[0][-1]
        below = e < SETTLE_M
        later = np.nonzero(~below[last_away:])[0]
        i = last_away + (later[-1] + 1 if len(later) else 0)
        out["recovery_1mm_s"] = float(ss_t[i] - ss_t[last_away]) if i < len(e) else None
    return out


def read(path, prefix=None, until="config", progress_label=None):
    """The log read for compute(log, until): its tables cut to the window as they are read (the plant's
    status to its last row in the window), so memory grows with the window, not with the log. For
    until="config" the window is the duration of the first controller's HDRAC_CONFIG read; when the log's
    last one states another, the log is read again with that. until=None (the end of the log) keeps every
    row of the tables but the plant's status."""
    columns = columns_used()
    columns["status"] -= set(STATUS_STRINGS)  # the last status's (Log.ends), not a column per row
    if until == "config":
        window = logread.Window(last=("plant_status",), from_config=_duration)
        log = logread.read_log(path, prefix, progress_label, columns=columns, window=window)
        until = config_duration(log)
        if (window.seconds == until) if window.known else until is None:
            return log
    window = logread.Window(until, last=("plant_status",)) if until is None or until >= 0 else None
    if window is None:
        columns = columns_used()
    return logread.read_log(path, prefix, progress_label, columns=columns, window=window)


SETTLE_ROWS = 20_000   # rows a stream holds while it waits for a configuration, a state or a status


def figures(path, prefix=None, until="config", touch_enter=TOUCH_ENTER_M, touch_exit=TOUCH_EXIT_M,
            progress_label=None):
    """(log, compute(read(path, prefix, until), until, ...)) with the figures accumulated as the log is read
    (metrics_stream), so memory does not grow with the window; the log's tables come out empty but the plant's
    status. A log without a controller configuration, a state or a status: after SETTLE_ROWS rows the stream
    stops waiting for it (logread.Window.settle_rows); when the log brings it later after all and it changes
    the window, the log is read again with the window the first reading learned. When the stream cannot give
    the figures exactly (metrics_stream), they are computed from the tables read as read() reads them."""
    from .metrics_stream import Stream
    columns = columns_used()
    if until == "config":
        window = logread.Window(last=("plant_status",), from_config=_duration, settle_rows=SETTLE_ROWS)
    elif until is None or until >= 0:
        window = logread.Window(until, last=("plant_status",), settle_rows=SETTLE_ROWS)
    else:
        window = None
    if window is not None:
        log = logread.read_log(path, prefix, progress_label, columns=columns, window=window,
                               sink=lambda p: Stream(window, p, touch_enter, touch_exit))
        end = config_duration(log) if until == "config" else until
        same = (window.seconds == end) if window.known else end is None
        if not same or window.contradicted:  # another duration than the first's, or a late one
            window = (logread.Window(end, last=("plant_status",), settle_rows=SETTLE_ROWS, firsts=window.first)
                      if end is None or end >= 0 else None)
            if window is not None:
                log = logread.read_log(path, log.prefix, progress_label, columns=columns, window=window,
                                       sink=lambda p: Stream(window, p, touch_enter, touch_exit))
        if window is not None and log.sink is not None:
            out = log.sink.figures(log, end)
            if out is not None:
                return log, out
    log = read(path, prefix, until, progress_label)
    return log, compute(log, until=until, touch_enter=touch_enter, touch_exit=touch_exit)


def compute(log, until="config", touch_enter=TOUCH_ENTER_M, touch_exit=TOUCH_EXIT_M):
    """until: seconds, "config" (the configured duration, else the end) or None (the end of the log)."""
    desc = log.describe()
    if until == "config":
        until = config_duration(log)
    out = {"log": log.path, "channel_prefix": log.prefix}
    out.update({k: desc[k] for k in ("name", "scheme", "variant", "damping", "task", "mode")})
    # the plant's engine: a log without plant.engine is ODE's (the only engine before there were two, and
    # the default, which the plant does not write); only a MuJoCo plant logs its version
    plant_cfg = log.config("plant") or {}
    out["engine"] = lookup(plant_cfg, "plant.engine") or "ode"
    out["engine_version"] = lookup(plant_cfg, "plant.engine_version")

    st, st_t = _cut(log.state, log.state_time(), until) if log.has("state") else ({}, np.zeros(0))
    ss, ss_t = _cut(log.status, log.status_time(), until) if log.has("status") else ({}, np.zeros(0))
    cm, _ = _cut(log.command, log.command_time(), until) if log.has("command") else ({}, np.zeros(0))
    ends = [a[-1] for a in (st_t, ss_t) if len(a)]
    out["window_s"] = [0.0, float(max(ends)) if ends else 0.0]

    # --- task error -------------------------------------------------------------------------------------
    if len(ss_t):
        err = ss["position_error"]
        out["final_error_m"] = float(err[-1])
        out["final_orientation_error_rad"] = float(ss["orientation_error"][-1])
        out["time_to_1mm_s"] = settle_time(ss_t, err)
        below = np.nonzero(err < SETTLE_M)[0]
        out["first_within_1mm_s"] = float(ss_t[below[0]]) if len(below) else None
        out["max_error_m"] = float(err.max())
        out["min_error_m"] = float(err.min())
        point = ss["ee_position"] if _controls_tool_point(ss, desc) else ss["wrist_center"]
        moved = np.nonzero(np.linalg.norm(point - point[0], axis=1) > SETTLE_M)[0]
        out["departure_1mm_s"] = float(ss_t[moved[0]]) if len(moved) else None
        wc = ss["wrist_center"][-1]
        tgt = ss["target_position"][-1]
        out["final_wrist_center_m"] = [float(x) for x in wc]
        out["final_target_m"] = [float(x) for x in tgt]
        out["final_ee_position_m"] = [float(x) for x in ss["ee_position"][-1]]
        controlled = ss["ee_position"][-1] if _controls_tool_point(ss, desc) else wc
        out["final_distance_to_target_m"] = float(np.linalg.norm(controlled - tgt))
        r_xy = np.hypot(ss["wrist_center"][:, 0], ss["wrist_center"][:, 1])
        out["final_wrist_radius_m"] = float(r_xy[-1])
        out["final_circle_distance_m"] = float(r_xy[-1] - N0_CIRCLE_RADIUS_M)
        out["min_circle_distance_m"] = float((r_xy - N0_CIRCLE_RADIUS_M).min())
        t_xy = float(np.hypot(tgt[0], tgt[1]))
        out["target_inside_circle"] = bool(t_xy < N0_CIRCLE_RADIUS_M)
        if out["target_inside_circle"] and t_xy > 0 and desc["task"] != "pose":
            nearest = np.array([tgt[0] * N0_CIRCLE_RADIUS_M / t_xy, tgt[1] * N0_CIRCLE_RADIUS_M / t_xy, tgt[2]])
            out["nearest_boundary_point_m"] = [float(x) for x in nearest]
            out["final_distance_to_nearest_boundary_point_m"] = float(np.linalg.norm(wc - nearest))

        # --- the N = 0 boundary -----------------------------------------------------------------------
        n = ss["sing_N"]
        out["boundary_touches"] = count_touches(n, touch_enter, touch_exit)
        out["touch_threshold_m"] = {"enter": touch_enter, "exit": touch_exit}
        out["n_sign_changes"] = sign_changes(n)
        out["min_abs_N_m"] = float(np.abs(n).min())
        out["final_N_m"] = float(n[-1])
        out["final_S5"] = float(ss["sing_S5"][-1])
        out["final_M_m2"] = float(ss["sing_M"][-1])

        out["rejected_by"] = {"controller": int(ss["rejected"].max())}
        by_reason = {k[len("rejected_"):]: int(ss[k].max()) for k in sorted(ss) if k.startswith("rejected_")}
        if by_reason:  # logs of a controller that reports its admission counters by reason
            out["controller_rejected_by_reason"] = by_reason
        out["overruns"] = int(ss["overruns"].max())
        out["compute_ns"] = _percentiles(ss["compute_ns"])
        faulted = ss["faults"] != 0
        out["faults"] = {"statuses_with_faults": int(faulted.sum()),
                         "mask": int(np.bitwise_or.reduce(ss["faults"])) if len(ss["faults"]) else 0,
                         "first_s": float(ss_t[faulted][0]) if faulted.any() else None}
    else:
        for k in ("final_error_m", "time_to_1mm_s", "boundary_touches", "rejected", "overruns"):
            out[k] = None

    # --- timing and the plant's own counters --------------------------------------------------------------
    if log.has("timing"):
        tm, _ = _cut(log.timing, log.seconds(log.timing["utime"]), until)
        if len(tm["utime"]):
            for key in ("compute_ns", "latency_ns", "lateness_ns"):
                if key in tm:
                    out[key] = _percentiles(tm[key])
            if "overruns" in tm:
                out["overruns"] = max(out.get("overruns") or 0, int(tm["overruns"].max()))
    if log.has("plant_status"):
        ps, _ = _cut(log.plant_status, log.seconds(log.plant_status["utime"]), until)
        if len(ps["utime"]):
            out["plant_status"] = {k: (v[-1].tolist() if getattr(v[-1], "ndim", 0) else
                                       v[-1].item() if hasattr(v[-1], "item") else v[-1])
                                   for k, v in ps.items() if k not in ("recv", "utime", "seq")}
            if "rejected" in ps:
                out.setdefault("rejected_by", {})["plant"] = int(ps["rejected"][-1])
    if "rejected_by" in out:
        out["rejected"] = sum(out["rejected_by"].values())

    # --- joint speeds -----------------------------------------------------------------------------------
    if len(st_t):
        t_end = st_t[-1]
        last = st_t > t_end - LAST_WINDOW_S
        qd = st["velocity"][last]
        out["joint_speed_rms_last_1s_rad_s"] = float(np.sqrt(np.mean(np.sum(qd ** 2, axis=1))))
        out["joint_speed_rms_per_joint_last_1s_rad_s"] = [float(x) for x in np.sqrt(np.mean(qd ** 2, axis=0))]
        out["max_abs_qd4_last_1s_rad_s"] = float(np.abs(qd[:, 3]).max())
        out["max_abs_qd6_last_1s_rad_s"] = float(np.abs(qd[:, 5]).max())
        out["final_joints_rad"] = [float(x) for x in st["position"][-1]]
        out["max_abs_torque_applied_Nm"] = [float(x) for x in np.abs(st["torque_applied"]).max(axis=0)]

        seq = st["seq"]
        d = np.diff(seq)
        out["state_seq_gaps"] = int(np.count_nonzero(d > 1))
        out["state_seq_missing"] = int(np.sum(d[d > 1] - 1))
        out["state_seq_backwards"] = int(np.count_nonzero(d < 0))
        out["state_repeats"] = int(np.count_nonzero(d == 0))
        flags, S = st["flags"], import_types().joint_state_t
        out["plant_flags"] = {name: int(np.count_nonzero(flags & bit)) for name, bit in
                              (("braking", S.FLAG_BRAKING), ("torque_clipped", S.FLAG_TORQUE_CLIPPED),
                               ("cmd_rejected", S.FLAG_CMD_REJECTED), ("resend", S.FLAG_RESEND),
                               ("fault", S.FLAG_FAULT))}
        out["plant_rejected_command_states"] = out["plant_flags"]["cmd_rejected"]
        answered = cm["state_seq"] if cm else np.zeros(0, np.int64)
        out["states_unanswered"] = int(np.setdiff1d(seq, answered).size)
    else:
        out["joint_speed_rms_last_1s_rad_s"] = None

    _limit_figures(log, out, st, cm, ss)
    if len(ss_t) and lookup(log.config("controller") or {}, "trajectory.kind") not in (None, "none"):
        out["path"] = path_figures(log, ss, ss_t, st, st_t, until, desc)

    out["messages"] = dict(sorted(log.counts.items()))
    if log.undecodable:
        out["undecodable"] = dict(sorted(log.undecodable.items()))
    if log.truncated_tail_bytes:
        out["truncated_tail_bytes"] = log.truncated_tail_bytes
    out["configs"] = {src: sum(1 for c in log.configs if c["source"] == src)
                      for src in sorted({c["source"] for c in log.configs})}
    dur = config_duration(log)
    if dur is not None:
        out["scenario_duration_s"] = dur
    ends_all = [log.end_seconds(t) for t in ("state", "status") if log.has(t) or t in log.ends]
    out["log_end_s"] = float(max(ends_all)) if ends_all else 0.0
    return out
