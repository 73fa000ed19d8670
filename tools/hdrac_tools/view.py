"""tools/hdrac view: the arm in 3D, as one self-contained HTML page (three.js, WebGL) of one or two logs.

The frames are the robot model's (robotmodel.py: the C++ library's forward kinematics of each logged q);
the page only places them. The page inlines three.js (from the meshcat package's bundle), its own script
(viewer/viewer.js) and the data, so it opens offline and fetches nothing.
"""
import base64
import os
import sys
import time

import numpy as np

from . import channels, logread
from .paths import ToolError
from .robotmodel import RobotModel, quaternions, urdf_of_config
from .viewpage import follows_path, rel_path, render_page, robot_description

READOUT_FIELDS = ("position_error", "orientation_error", "sigma_min", "rho", "rho_r", "sing_N", "faults")
MAX_FRAMES = 20000   # per log: about 10 MB of page for a 6-joint arm
# What log_scene reads of each table (read_log keeps utime and recv too): a whole log read without the rest
COLUMNS = {"state": {"position", "num_joints"}, "status": set(READOUT_FIELDS) | {
    "torque_command", "desired_position", "desired_velocity", "desired_orientation", "target_position", "target_orientation"},
    "command": {"torque"}, "target": {"position"}, "timing": set(), "plant_status": {"mode"}}


def b64(a):
    return base64.b64encode(np.ascontiguousarray(a, dtype="<f8").tobytes()).decode("ascii")


def model_of_log(log):
    """The robot model a log ran: the URDF its controller's HDRAC_CONFIG names (or the plant's)."""
    config = log.config("controller") or log.config("plant")
    return RobotModel.load(urdf_of_config(config))


def _align(utimes, sorted_utimes):
    """For each utime, the index of the last entry of sorted_utimes <= it (-1 if none)."""
    return np.searchsorted(sorted_utimes, utimes, side="right") - 1


def _aligned(table, key, idx, width=None):
    """Column key of table at rows idx (NaN where idx < 0 or the column is absent)."""
    col = table.get(key)
    shape = (len(idx),) if width is None else (len(idx), width)
    out = np.full(shape, np.nan)
    if col is None or len(col) == 0:
        return out
    col = np.asarray(col, dtype=float)
    if width is not None and (col.ndim != 2 or col.shape[1] != width):
        return out
    ok = idx >= 0
    out[ok] = col[idx[ok]]
    return out


def _sorted_table(table):
    if not len(table.get("utime", ())):
        return table, np.zeros(0, dtype=np.int64)
    order = np.argsort(table["utime"], kind="stable")
    return {k: np.asarray(v)[order] for k, v in table.items()}, np.asarray(table["utime"])[order]


class _StateTimes:
    """read_log sink of the first pass: each state's place in the log (_index) and utime, nothing else."""

    def __init__(self):
        self.index, self.utime = [], []

    def add(self, table, cols):
        if table == "state":
            self.index.append(np.asarray(cols["_index"]))
            self.utime.append(np.asarray(cols["utime"]))

    def note_config(self, entry):
        pass


class _SceneRows:
    """read_log sink of the second pass: of the states, the frames log_scene would choose (by their _index);
    of every other table, the rows log_scene's alignment can pick: per span (K[j-1], K[j]] of the kept states'
    utimes K the row of the largest utime, the later in the log on a tie (the last row at or before K[j] is the
    largest of the spans up to j), plus the table's first row (so that has() answers as for the whole table)
    and, of the statuses, the first with a desired velocity (log_scene asks whether any has one). Extra real
    rows never change what the alignment picks: a span's largest is kept beside them."""

    def __init__(self, kept_index, kept_utimes):
        self.kept_index = kept_index
        self.K = np.sort(kept_utimes)
        self.tables = {}

    def add(self, table, cols):
        cols = {k: np.asarray(v) for k, v in cols.items()}
        if table == "state":
            cols = {k: v[np.isin(cols["_index"], self.kept_index)] for k, v in cols.items()}
        have = self.tables.get(table)
        if have is not None:
            try:
                cols = {k: np.concatenate([have[k], cols[k]]) for k in have}
            except ValueError:
                raise ToolError(f"a column of {table} changes size within the log")
        self.tables[table] = cols if table == "state" or not len(cols["utime"]) else self._reduced(table, cols)

    def _reduced(self, table, t):
        """t's rows that the alignment can pick, its first row and (statuses) its first with a desired velocity."""
        u, idx = t["utime"], t["_index"]
        j = np.searchsorted(self.K, u, side="left")
        order = np.lexsort((idx, u, j))
        keep = np.zeros(len(u), bool)
        keep[order[np.append(j[order][1:] != j[order][:-1], True)]] = True  # each span's last
        keep[j >= len(self.K)] = False
        keep[np.argmin(idx)] = True
        if table == "status" and "desired_velocity" in t:
            moving = np.flatnonzero(np.any(t["desired_velocity"].reshape(len(u), -1) != 0, axis=1))
            if len(moving):
                keep[moving[np.argmin(idx[moving])]] = True
        return {k: v[keep] for k, v in t.items()}

    def note_config(self, entry):
        pass

    def table(self, name):
        """The kept rows in log order, without _index."""
        t = self.tables.get(name)
        if t is None:
            return None
        order = np.argsort(t["_index"], kind="stable")
        return {k: v[order] for k, v in t.items() if k != "_index"}


def read_scene_log(path, prefix=None, max_frames=MAX_FRAMES):
    """The log as log_scene needs it, in memory that holds the chosen rows and 16 bytes a state: two passes,
    the first for the states' times, the second keeping only what the frames use (_SceneRows). log_scene
    gives the same scene, to the bit, as from the whole log. Returns (log, states read)."""
    times = {}
    first = logread.read_log(path, prefix, columns={t: set() for t in COLUMNS}, window=logread.Window(None),
                             sink=lambda p: times.setdefault(p, _StateTimes()))
    st = times.get(first.prefix) or _StateTimes()
    index = np.concatenate(st.index) if st.index else np.zeros(0, np.int64)
    utime = np.concatenate(st.utime) if st.utime else np.zeros(0, np.int64)
    order = np.argsort(index, kind="stable")
    index, utime = index[order], utime[order]
    count = len(index)
    keep = np.unique(np.linspace(0, count - 1, min(count, max_frames)).round().astype(int)) if count else []
    rows = {}
    log = logread.read_log(path, first.prefix, columns=COLUMNS, window=logread.Window(None),
                           sink=lambda p: rows.setdefault(p, _SceneRows(index[keep], utime[keep])))
    sink = rows.get(log.prefix)
    for name in logread.TABLES.values():
        t = sink.table(name) if sink is not None else None
        if t is not None:
            setattr(log, name, t)
    return log, count


def log_scene(log, label, max_frames=MAX_FRAMES, states=None):
    """The page's data for one log: per state (frame) its time, the model's frames at its q, the controlled
    point, the target, and the status readout at that state. A log of more than max_frames states keeps
    max_frames of them, evenly spread from the first to the last. states: how many the log has, when `log`
    holds only the chosen ones (read_scene_log)."""
    if not log.has("state"):
        raise ToolError(f"{log.path}: no HDRAC_STATE in this log: nothing to show")
    count = len(log.state["utime"])
    if states is None:
        states = log.counts.get(log.prefix + channels.STATE, count) if "state" in log.thinned else count
    keep = np.unique(np.linspace(0, count - 1, min(count, max_frames)).round().astype(int))
    st = {k: np.asarray(v)[keep] for k, v in log.state.items()}
    q = np.asarray(st["position"], dtype=float)
    if "num_joints" in st and len(set(np.asarray(st["num_joints"]).tolist())) > 1:
        raise ToolError(f"{log.path}: HDRAC_STATE.num_joints changes within the log")
    model = model_of_log(log)
    n = model.num_joints
    if q.ndim != 2 or q.shape[1] != n:
        raise ToolError(f"{log.path}: the states have {q.shape[1] if q.ndim == 2 else 0} joints, the robot "
                        f"model {rel_path(model.path)} has {n}")
    desc = log.describe()
    task = desc.get("task") or "position"
    poses = np.empty((len(q), n + 1, 7))
    point = np.empty((len(q), 3))
    for k, qk in enumerate(q):
        pos, rot, wrist = model.matrices(qk)
        poses[k, :, :3] = pos
        poses[k, :, 3:] = quaternions(rot)
        point[k] = pos[n] if task == "pose" else wrist
    status, status_ut = _sorted_table(log.status if log.has("status") else {})
    si = _align(st["utime"], status_ut)
    readout = {key: _aligned(status, key, si) for key in READOUT_FIELDS if key in status}
    torque = _aligned(status, "torque_command", si, n) if "torque_command" in status else None
    if torque is None and log.has("command"):
        command, command_ut = _sorted_table(log.command)
        torque = _aligned(command, "torque", _align(st["utime"], command_ut), n)
    target = target_q = desired = desired_q = None
    if "desired_position" in status and (follows_path(log.config("controller")) or np.any(
            np.asarray(status.get("desired_velocity", 0.0)) != 0)):
        desired = _aligned(status, "desired_position", si, 3)   # a trajectory's set-point x_d
        if task == "pose" and "desired_orientation" in status:
            desired_q = _aligned(status, "desired_orientation", si, 4)   # and its frame R_d
    if "target_position" in status:
        target = _aligned(status, "target_position", si, 3)
        if task == "pose":
            target_q = _aligned(status, "target_orientation", si, 4)
    if log.has("target"):   # before the first status, or with no status: the targets sent
        tgt, tgt_ut = _sorted_table(log.target)
        ti = _align(st["utime"], tgt_ut)
        sent = _aligned(tgt, "position", ti, 3)
        target = sent if target is None else np.where(np.isnan(target), sent, target)
    if target is None:
        cfg = logread.lookup(log.config("controller") or {}, "target.position")
        if isinstance(cfg, list) and len(cfg) == 3:
            target = np.tile(np.asarray(cfg, dtype=float), (len(q), 1))
    zs = poses[:, :, 2].ravel()
    for extra in (target, desired):
        if extra is not None:
            zs = np.concatenate([zs, extra[:, 2][np.isfinite(extra[:, 2])]])
    robot = robot_description(model, z_range=(zs.min(), zs.max()))
    robot["task"] = task
    return {
        "label": label,
        "path": log.path,
        "robot": robot,
        "task": task,
        "controlled": "tool" if task == "pose" else "wrist centre",
        "states": states,
        "t": b64(log.seconds(st["utime"])),
        "poses": b64(poses),
        "point": b64(point),
        "target": b64(target) if target is not None else None,
        "target_orientation": b64(target_q) if target_q is not None else None,
        "desired": b64(desired) if desired is not None else None,
        "desired_orientation": b64(desired_q) if desired_q is not None else None,
        "readout": {k: b64(v) for k, v in readout.items()},
        "torque": b64(torque) if torque is not None else None,
    }


def write_page(log_paths, out_path, prefix=None, max_frames=MAX_FRAMES, stream=False):
    """stream: each table read in bounded memory (logread.Thinning, sample=True): the frames are the last
    state of each of at most max_frames equal spans of time, each with the last status, command and target at
    or before it."""
    from .plots import labels
    if stream:
        thin = logread.Thinning(max(1, max_frames // 2), sample=True)
        logs = [logread.read_log(p, prefix, thin=thin) for p in log_paths]
        counts = [None] * len(logs)
    else:   # the rows the frames use of the columns the page uses (the last row of each table whole)
        logs, counts = zip(*[read_scene_log(p, prefix, max_frames) for p in log_paths])
    for log in logs:
        logread.report_unreadable(log, "view")
    data = {"version": 1, "live": None, "created": time.strftime("%Y-%m-%d %H:%M:%S"),
            "logs": [log_scene(log, lab, max_frames, n) for log, lab, n in zip(logs, labels(logs), counts)]}
    for d in data["logs"]:
        if d["states"] > max_frames:
            print(f"hdrac view: {d['path']}: {d['states']} states, {max_frames} of them shown (--max-frames)",
                  file=sys.stderr)
    title = "hdrac view: " + " vs ".join(d["label"] for d in data["logs"])
    page = render_page(data, title)
    os.makedirs(os.path.dirname(os.path.abspath(out_path)), exist_ok=True)
    tmp = out_path + ".tmp"
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(page)
    os.replace(tmp, out_path)
    return out_path
