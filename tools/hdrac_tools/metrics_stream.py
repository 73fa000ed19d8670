"""The figures of metrics.compute accumulated chunk by chunk as the log is read (logread.read_log(sink=...)), so
memory does not grow with the window: running extremes, counts, firsts and lasts, the touch counters carried
across chunks, the last second of states, the integer timings as counts per value, the state and answered
sequence numbers as runs. What numpy sums pairwise over the whole window (the path's RMS figures) is kept as
compact float64 columns of the derived series (tracking, projection and orientation error), 8 bytes a status
each, and summed at the end as compute sums it: every figure is compute's to the last bit.

Some figures depend on what only the end of the log says (the task, the controlled point, the PUMA's reach, a
trajectory: the last configuration and the last status); they are accumulated for what the first status
chunk and the configurations read by then say, and Stream.figures returns None when the end says otherwise,
or when the last second of states reaches rows already let go (utime going back): metrics then reads the
log into tables and computes from them.
"""

import numpy as np

from . import metrics as M
from .logread import lookup
from .paths import import_types


def _first(mask):
    i = np.flatnonzero(mask)
    return int(i[0]) if len(i) else None


def _argmax_merge(best, values, utime):
    """(value, utime) of the first maximum so far (np.argmax's: the first NaN, else the first largest)."""
    if not len(values):
        return best
    k = int(np.argmax(values))
    v = values[k]
    if best is None:
        return v, int(utime[k])
    if np.isnan(best[0]):
        return best
    if np.isnan(v) or v > best[0]:
        return v, int(utime[k])
    return best


def _max(a, b):
    return b if a is None else np.maximum(a, b)


def _min(a, b):
    return b if a is None else np.minimum(a, b)


class Counts:
    """An integer series as counts per distinct value (its order dropped: what percentiles and an exact
    integer mean need)."""

    def __init__(self):
        self.values = np.zeros(0, np.int64)
        self.counts = np.zeros(0, np.int64)
        self.n = 0

    def add(self, v):
        v = np.asarray(v, dtype=np.int64)
        if not len(v):
            return
        u, c = np.unique(v, return_counts=True)
        values, which = np.unique(np.concatenate([self.values, u]), return_inverse=True)
        counts = np.zeros(len(values), np.int64)
        np.add.at(counts, which, np.concatenate([self.counts, c]))
        self.values, self.counts = values, counts
        self.n += len(v)

    @property
    def nbytes(self):
        return self.values.nbytes + self.counts.nbytes

    def exact_mean(self):
        """Whether every partial sum of the series as floats is an integer below 2**53, so any order of
        summing gives numpy's mean."""
        return not len(self.values) or float(np.abs(self.values).max()) * self.n < 2.0 ** 53

    def percentiles(self):
        """metrics._percentiles of the series: numpy's percentiles of its values in sorted order (they depend on
        the values, not their order), its exact mean. One float64 array of the series, partitioned in place."""
        if not self.n:
            return None
        v = np.repeat(self.values.astype(float), self.counts)
        p50, p99 = (float(np.percentile(v, q, overwrite_input=True)) for q in (50, 99))
        return {"p50": p50, "p99": p99, "max": float(v.max()), "mean": float(v.mean())}


class Runs:
    """A set of integers as disjoint runs of consecutive ones."""

    def __init__(self):
        self.starts, self.ends = [], []
        self.pending = 0

    def add(self, v):
        u = np.unique(np.asarray(v, dtype=np.int64))
        if not len(u):
            return
        br = np.flatnonzero(np.diff(u) != 1)
        self.starts.append(u[np.r_[0, br + 1]])
        self.ends.append(u[np.r_[br, len(u) - 1]])
        self.pending += 1
        if self.pending >= 64:
            self._merge()

    def _merge(self):
        if not self.starts:
            self.starts, self.ends = [np.zeros(0, np.int64)], [np.zeros(0, np.int64)]
        s, e = np.concatenate(self.starts), np.concatenate(self.ends)
        order = np.argsort(s, kind="stable")
        s, e = s[order], e[order]
        if len(s):
            reach = np.maximum.accumulate(e)
            new = np.r_[True, s[1:] > reach[:-1] + 1]
            begin = np.flatnonzero(new)
            last = np.r_[begin[1:], len(s)] - 1
            s, e = s[begin], reach[last]
        self.starts, self.ends, self.pending = [s], [e], 0

    @property
    def nbytes(self):
        return sum(a.nbytes for a in self.starts + self.ends)

    def runs(self):
        self._merge()
        return self.starts[0], self.ends[0]

    def size(self):
        s, e = self.runs()
        return int(np.sum(e - s + 1))

    def size_without(self, other):
        """|self \\ other|: np.setdiff1d(self, other).size."""
        s, e = self.runs()
        os_, oe = other.runs()
        inter, j = 0, 0
        for a, b in zip(s.tolist(), e.tolist()):
            while j < len(os_) and oe[j] < a:
                j += 1
            k = j
            while k < len(os_) and os_[k] <= b:
                inter += min(b, int(oe[k])) - max(a, int(os_[k])) + 1
                k += 1
        return self.size() - inter


class Column:
    """A float64 (or other) series grown in place, in log order."""

    def __init__(self, dtype=float):
        self.a = np.empty(4096, dtype)
        self.n = 0

    def add(self, v):
        end = self.n + len(v)
        if end > len(self.a):
            self.a.resize(max(end, len(self.a) + len(self.a) // 4), refcheck=False)
        self.a[self.n:end] = v
        self.n = end

    def values(self):
        return self.a[:self.n]

    @property
    def nbytes(self):
        return self.a.nbytes


class Stream:
    """One prefix's figures as its chunks come (logread.read_log(window=w, sink=lambda p: Stream(w, p, ...))).
    The chunks are cut to the window's seconds (None: the log's end) as compute cuts its tables, once those
    seconds and the log's first time (its first state and first status) are known; held until then, or until
    the window settles (Window.settle_rows) for a log that lacks one of them."""

    TAIL_MARGIN_US = 1_000_000   # the states kept beyond the last second, so a late row a little back in time
    #                              is still among them

    def __init__(self, window, prefix, touch_enter=M.TOUCH_ENTER_M, touch_exit=M.TOUCH_EXIT_M):
        self.window, self.prefix, self.until, self.enter, self.exit = window, prefix, None, touch_enter, touch_exit
        self.types = import_types()
        self.configs = []
        self.held = []        # (table, columns) until the first time is known
        self.held_rows = self.held_rows_max = 0
        self.firsts = {}      # "state"/"status" -> utime of its first row
        self.t0 = None
        self.assumed = None   # (task, tool point, reach, path) the status chunks are accumulated for
        self.st = self.ss = self.cm = self.tm = None
        self.n = {"state": 0, "status": 0, "command": 0, "timing": 0}
        self.last = {}        # table -> its last row in the window (column -> value)

    # --- input ------------------------------------------------------------------------------------------
    def note_config(self, entry):
        self.configs.append(entry)

    def config(self, source):
        for c in reversed(self.configs):
            if c["source"] == source and c["data"] is not None:
                return c["data"]
        return None

    def add(self, table, cols):
        if table not in self.n:
            return
        if table in ("state", "status") and table not in self.firsts and len(cols["utime"]):
            self.firsts[table] = int(cols["utime"][0])
        if self.t0 is None:
            self.held.append((table, cols))
            self.held_rows += len(cols["utime"])
            self.held_rows_max = max(self.held_rows_max, self.held_rows)
            if self.window.known and self.window.t0(self.prefix) is not None:
                self._release()
            return
        self._take(table, cols)

    def _first_utime(self):
        t0 = self.window.t0(self.prefix)
        return t0 if t0 is not None else min(self.firsts.values()) if self.firsts else 0

    def _release(self):
        self.t0 = self._first_utime()
        self.until = self.window.seconds if self.window.known else None
        held, self.held, self.held_rows = self.held, [], 0
        for table, cols in held:
            self._take(table, cols)

    def _take(self, table, cols):
        if self.until is not None:
            t = (np.asarray(cols["utime"], dtype=np.int64) - self.t0) / 1e6
            keep = t <= self.until + 1e-12
            if not keep.all():
                cols = {k: v[keep] for k, v in cols.items()}
        if not len(cols["utime"]):
            return
        self.n[table] += len(cols["utime"])
        self.last[table] = {k: v[-1] if v.dtype == object else np.array(v[-1]) for k, v in cols.items()}
        getattr(self, "_" + table)(cols)

    # --- the states ---------------------------------------------------------------------------------------
    def _state(self, c):
        s = self.st
        if s is None:
            s = self.st = {"first_utime": int(c["utime"][0]), "prev_seq": None, "gaps": 0, "missing": 0,
                           "backwards": 0, "repeats": 0, "flags": dict.fromkeys(("braking", "torque_clipped",
                           "cmd_rejected", "resend", "fault"), 0), "vel_max": None, "tau_max": None,
                           "q_max": None, "q_min": None, "seq": Runs(), "tail": [], "dropped_max_utime": None,
                           "newest": None, "diverged_utime": None}
        seq = np.asarray(c["seq"], dtype=np.int64)
        d = np.diff(seq) if s["prev_seq"] is None else np.diff(np.r_[s["prev_seq"], seq])
        s["prev_seq"] = int(seq[-1])
        s["gaps"] += int(np.count_nonzero(d > 1))
        s["missing"] += int(np.sum(d[d > 1] - 1))
        s["backwards"] += int(np.count_nonzero(d < 0))
        s["repeats"] += int(np.count_nonzero(d == 0))
        S = self.types.joint_state_t
        flags = c["flags"]
        for name, bit in (("braking", S.FLAG_BRAKING), ("torque_clipped", S.FLAG_TORQUE_CLIPPED),
                          ("cmd_rejected", S.FLAG_CMD_REJECTED), ("resend", S.FLAG_RESEND), ("fault", S.FLAG_FAULT)):
            s["flags"][name] += int(np.count_nonzero(flags & bit))
        s["seq"].add(seq)
        if "velocity" in c:
            v = np.asarray(c["velocity"], dtype=float)
            s["vel_max"] = _max(s["vel_max"], np.abs(v).max(axis=0))
            speed = np.abs(c["velocity"]).max(axis=1)
            bad = _first((speed > M.DIVERGED_RAD_S) | ((flags & S.FLAG_FAULT) != 0))
            if bad is not None and s["diverged_utime"] is None:
                s["diverged_utime"] = int(c["utime"][bad])
        if "torque_applied" in c:
            s["tau_max"] = _max(s["tau_max"], np.abs(np.asarray(c["torque_applied"], dtype=float)).max(axis=0))
        if "position" in c:
            q = np.asarray(c["position"])
            s["q_max"], s["q_min"] = _max(s["q_max"], q.max(axis=0)), _min(s["q_min"], q.min(axis=0))
        # the last second: whole chunks let go once they are all a margin older than the newest row
        ut = np.asarray(c["utime"], dtype=np.int64)
        s["newest"] = int(ut.max()) if s["newest"] is None else max(s["newest"], int(ut.max()))
        s["tail"].append((ut, c["velocity"]))
        horizon = s["newest"] - int(M.LAST_WINDOW_S * 1e6) - self.TAIL_MARGIN_US
        while len(s["tail"]) > 1 and s["tail"][0][0].max() < horizon:
            old = int(s["tail"].pop(0)[0].max())
            s["dropped_max_utime"] = old if s["dropped_max_utime"] is None else max(s["dropped_max_utime"], old)

    # --- the commands -------------------------------------------------------------------------------------
    def _command(self, c):
        m = self.cm
        if m is None:
            m = self.cm = {"answered": Runs(), "tau_max": None}
        m["answered"].add(c["state_seq"])
        if "torque" in c:
            m["tau_max"] = _max(m["tau_max"], np.abs(np.asarray(c["torque"], dtype=float)).max(axis=0))

    # --- the timing ---------------------------------------------------------------------------------------
    def _timing(self, c):
        t = self.tm
        if t is None:
            t = self.tm = {k: Counts() for k in ("compute_ns", "latency_ns", "lateness_ns") if k in c}
            t["overruns"] = None
        for k in ("compute_ns", "latency_ns", "lateness_ns"):
            if k in t:
                t[k].add(c[k])
        if "overruns" in c:
            peak = int(c["overruns"].max())
            t["overruns"] = peak if t["overruns"] is None else max(t["overruns"], peak)

    # --- the statuses -------------------------------------------------------------------------------------
    def _assume(self, c):
        """What the figures of a status depend on that the end of the log decides, as known now."""
        ctl = self.config("controller") or {}
        task = lookup(ctl, "controller.task", "task") or (c["task"][-1] if "task" in c else None) or None
        last = {k: v[-1:] for k, v in c.items()}
        tool = M._controls_tool_point(last, {"task": task})
        path = lookup(ctl, "trajectory.kind") not in (None, "none")
        reach = None
        if path and task != "pose":
            reach = M.puma_reach(_Configs(self.configs))
        return task, bool(tool), reach, path

    def _status(self, c):
        s = self.ss
        if s is None:
            self.assumed = self._assume(c)
            task, tool, reach, path = self.assumed
            s = self.ss = {
                "first_utime": int(c["utime"][0]),
                "point0": {k: np.array(c[k][0]) for k in ("ee_position", "wrist_center")},
                "first_below": None, "settle": int(c["utime"][0]), "settle_next": False,
                "err_max": None, "err_min": None, "moved": {"ee_position": None, "wrist_center": None},
                "circle_min": None, "touch": (0, None, None), "sign": (0, None), "absn_min": None,
                "rejected": None, "by_reason": {}, "overruns": None, "compute_ns": Counts(),
                "faulted": 0, "mask": 0, "first_fault": None,
                "scale_min": None, "scaled": 0, "infeasible": 0}
            if path:
                s["path"] = {"e": Column(), "e_max": None, "th": Column() if task == "pose" else None, "th_max": None,
                             "core_error": None, "pe": Column() if reach is not None and not tool else None,
                             "where": Column(np.int8), "away_first": None, "away_last": None,
                             "sphere": (0, None, None, None), "cyl_first": None, "prev_n": None, "rows": 0,
                             "away_last_index": None, "settle": None,
                             "off_max": {1: None, 2: None}}
        task, tool, reach, path = self.assumed
        ut = np.asarray(c["utime"], dtype=np.int64)
        err = c["position_error"]
        below = err < M.SETTLE_M
        if s["first_below"] is None and below.any():
            s["first_below"] = int(ut[_first(below)])
        above = np.flatnonzero(~below)
        if len(above):
            k = int(above[-1]) + 1
            s["settle_next"] = k >= len(ut)
            s["settle"] = None if s["settle_next"] else int(ut[k])
        elif s["settle_next"]:
            s["settle"], s["settle_next"] = int(ut[0]), False
        s["err_max"], s["err_min"] = _max(s["err_max"], err.max()), _min(s["err_min"], err.min())
        for key, first in s["moved"].items():
            if first is None:
                moved = _first(np.linalg.norm(c[key] - s["point0"][key], axis=1) > M.SETTLE_M)
                if moved is not None:
                    s["moved"][key] = int(ut[moved])
        r_xy = np.hypot(c["wrist_center"][:, 0], c["wrist_center"][:, 1])
        s["circle_min"] = _min(s["circle_min"], (r_xy - M.N0_CIRCLE_RADIUS_M).min())
        n = c["sing_N"]
        count, inside, prev = s["touch"]
        s["touch"] = M.band_entries(np.abs(n), M.n_crossings(n, prev), self.enter, self.exit, count, inside) + (
            n[-1],)
        s["sign"] = _sign_changes(n, *s["sign"])
        s["absn_min"] = _min(s["absn_min"], np.abs(n).min())
        s["rejected"] = _max(s["rejected"], int(c["rejected"].max()))
        for k in c:
            if k.startswith("rejected_"):
                s["by_reason"][k] = max(s["by_reason"].get(k, int(c[k].max())), int(c[k].max()))
        s["overruns"] = _max(s["overruns"], int(c["overruns"].max()))
        s["compute_ns"].add(c["compute_ns"])
        faulted = c["faults"] != 0
        s["faulted"] += int(faulted.sum())
        s["mask"] |= int(np.bitwise_or.reduce(c["faults"]))
        if s["first_fault"] is None and faulted.any():
            s["first_fault"] = int(ut[_first(faulted)])
        if "limit_scale" in c:
            sc = c["limit_scale"]
            s["scale_min"] = _min(s["scale_min"], sc.min(axis=0))
            s["scaled"] += int(np.count_nonzero((sc < 1.0).any(axis=1)))
            s["infeasible"] += int(np.count_nonzero(c["limit_flags"] & self.types.controller_status_t.LIMIT_INFEASIBLE))
        if "path" in s:
            self._path(c, ut, s["path"], task, tool, reach)

    def _path(self, c, ut, p, task, tool, reach):
        xd = c["desired_position"] if "desired_position" in c else c["target_position"]
        x = c["ee_position"] if tool else c["wrist_center"]
        e = np.linalg.norm(xd - x, axis=1)
        p["e"].add(e)
        p["e_max"] = _argmax_merge(p["e_max"], e, ut)
        if p["th"] is not None:
            th = M.orientation_errors(c)
            p["th"].add(th)
            p["th_max"] = _argmax_merge(p["th_max"], th, ut)
        above = np.flatnonzero(~(e < M.SETTLE_M))
        if len(above):
            k = int(above[-1]) + 1
            p["settle"] = (p["rows"] + k, int(ut[k]) if k < len(ut) else None)
        elif p["settle"] is not None and p["settle"][1] is None:
            p["settle"] = (p["settle"][0], int(ut[0]))
        core = _first(c["faults"] & self.types.controller_status_t.FAULT_CORE_ERROR)
        if p["core_error"] is None and core is not None:
            p["core_error"] = int(ut[core])
        base = p["rows"]
        p["rows"] += len(ut)
        if p["pe"] is None:
            return
        r_cyl, r_sph = reach
        proj, where = M.project_reachable(xd, r_cyl, r_sph)
        p["pe"].add(np.linalg.norm(x - proj, axis=1))
        p["where"].add(where.astype(np.int8))
        away = where != 0
        if away.any():
            if p["away_first"] is None:
                p["away_first"] = int(ut[_first(away)])
            j = int(np.flatnonzero(away)[-1])
            p["away_last"], p["away_last_index"] = int(ut[j]), base + j
        off_sphere = r_sph - np.linalg.norm(x, axis=1)
        band = (np.sqrt(r_cyl ** 2 + M.TOUCH_ENTER_M ** 2) - r_cyl, np.sqrt(r_cyl ** 2 + M.TOUCH_EXIT_M ** 2) - r_cyl)
        m = c["sing_M"]
        touches, inside, first, prev_m = p["sphere"]
        crossed = m * np.r_[[prev_m if prev_m is not None else 0.0], m[:-1]] < 0
        touches, inside = M.band_entries(off_sphere, crossed, band[0], band[1], touches, inside)
        if first is None:
            i = _first((off_sphere < band[0]) | crossed)
            first = (base + i, int(ut[i])) if i is not None else None
        p["sphere"] = (touches, inside, first, m[-1])
        n = c["sing_N"]
        if p["cyl_first"] is None:
            prev = np.r_[[p["prev_n"]] if p["prev_n"] is not None else [n[0]], n[:-1]]
            hit = (np.abs(n) < M.TOUCH_ENTER_M) | (n * prev < 0)
            if p["prev_n"] is None:
                hit[0] = abs(n[0]) < M.TOUCH_ENTER_M
            k = _first(hit)
            if k is not None:
                p["cyl_first"] = (base + k, int(ut[k]))
        p["prev_n"] = n[-1]
        idx = base + np.arange(len(ut))
        rxy = np.hypot(x[:, 0], x[:, 1])
        for kind, off, first_of in ((2, off_sphere, p["sphere"][2]), (1, rxy - r_cyl, p["cyl_first"])):
            if first_of is None:
                continue
            after = away & (idx >= first_of[0])
            if after.any():
                p["off_max"][kind] = _max(p["off_max"][kind], np.abs(off[after]).max())

    def kept_bytes(self):
        """The bytes of what the stream holds that grows with the window: the path's columns, the counts per
        value, the sequence runs, the last second of states."""
        n = 0
        if self.ss is not None:
            n += self.ss["compute_ns"].nbytes
            p = self.ss.get("path")
            if p is not None:
                n += sum(c.nbytes for c in (p["e"], p["th"], p["pe"], p["where"]) if c is not None)
        if self.tm is not None:
            n += sum(v.nbytes for k, v in self.tm.items() if k != "overruns")
        if self.st is not None:
            n += self.st["seq"].nbytes + sum(u.nbytes + v.nbytes for u, v in self.st["tail"])
        if self.cm is not None:
            n += self.cm["answered"].nbytes
        return n

    # --- the end --------------------------------------------------------------------------------------------
    def seconds(self, utime):
        return (np.asarray([utime], dtype=np.int64) - self.t0) / 1e6

    def sec(self, utime):
        return float(self.seconds(utime)[0])

    def figures(self, log, until):
        """compute(log, until)'s dict (log: read with this stream as its sink), or None when this stream
        cannot give it exactly."""
        if self.t0 is None:
            self._release()
        elif self.until is None:  # nothing was cut by it: a first state or status read late still counts
            self.t0 = self._first_utime()
        log.first_rows.update({t: {"utime": u} for t, u in self.firsts.items()})  # the log's first time
        if self.n["status"]:
            last = {k: np.asarray([v]) for k, v in self.last["status"].items()}
            desc = log.describe()
            ctl = log.config("controller") or {}
            path = lookup(ctl, "trajectory.kind") not in (None, "none")
            tool = bool(M._controls_tool_point(last, desc))
            reach = M.puma_reach(log) if path and desc["task"] != "pose" else None
            task, a_tool, a_reach, a_path = self.assumed
            if path and (not a_path or task != desc["task"] or (a_tool != tool) or a_reach != reach):
                return None
            if not path and (task != desc["task"] or a_tool != tool):
                return None
        if self.n["state"]:
            s = self.st
            t_end = self.sec(self.last["state"]["utime"])
            if s["dropped_max_utime"] is not None and self.sec(s["dropped_max_utime"]) > t_end - M.LAST_WINDOW_S:
                return None
        if self.ss is not None and not self.ss["compute_ns"].exact_mean():
            return None
        if self.tm is not None and not all(v.exact_mean() for k, v in self.tm.items() if k != "overruns"):
            return None
        return self._figures(log, until)

    def _figures(self, log, until):
        desc = log.describe()
        out = {"log": log.path, "channel_prefix": log.prefix}
        out.update({k: desc[k] for k in ("name", "scheme", "variant", "damping", "task", "mode")})
        plant_cfg = log.config("plant") or {}
        out["engine"] = lookup(plant_cfg, "plant.engine") or "ode"
        out["engine_version"] = lookup(plant_cfg, "plant.engine_version")
        ends = [self.sec(self.last[t]["utime"]) for t in ("state", "status") if self.n[t]]
        out["window_s"] = [0.0, float(max(ends)) if ends else 0.0]
        s, L = self.ss, self.last.get("status")
        if self.n["status"]:
            out["final_error_m"] = float(L["position_error"])
            out["final_orientation_error_rad"] = float(L["orientation_error"])
            out["time_to_1mm_s"] = (self.sec(s["settle"]) if L["position_error"] < M.SETTLE_M else None)
            out["first_within_1mm_s"] = self.sec(s["first_below"]) if s["first_below"] is not None else None
            out["max_error_m"] = float(s["err_max"])
            out["min_error_m"] = float(s["err_min"])
            moved = s["moved"]["ee_position" if self.assumed[1] else "wrist_center"]
            out["departure_1mm_s"] = self.sec(moved) if moved is not None else None
            wc, tgt = L["wrist_center"], L["target_position"]
            out["final_wrist_center_m"] = [float(x) for x in wc]
            out["final_target_m"] = [float(x) for x in tgt]
            out["final_ee_position_m"] = [float(x) for x in L["ee_position"]]
            controlled = L["ee_position"] if self.assumed[1] else wc
            out["final_distance_to_target_m"] = float(np.linalg.norm(controlled - tgt))
            r_xy = np.hypot(np.asarray([wc[0]]), np.asarray([wc[1]]))
            out["final_wrist_radius_m"] = float(r_xy[-1])
            out["final_circle_distance_m"] = float(r_xy[-1] - M.N0_CIRCLE_RADIUS_M)
            out["min_circle_distance_m"] = float(s["circle_min"])
            t_xy = float(np.hypot(tgt[0], tgt[1]))
            out["target_inside_circle"] = bool(t_xy < M.N0_CIRCLE_RADIUS_M)
            if out["target_inside_circle"] and t_xy > 0 and desc["task"] != "pose":
                nearest = np.array([tgt[0] * M.N0_CIRCLE_RADIUS_M / t_xy, tgt[1] * M.N0_CIRCLE_RADIUS_M / t_xy, tgt[2]])
                out["nearest_boundary_point_m"] = [float(x) for x in nearest]
                out["final_distance_to_nearest_boundary_point_m"] = float(np.linalg.norm(wc - nearest))
            out["boundary_touches"] = s["touch"][0]
            out["touch_threshold_m"] = {"enter": self.enter, "exit": self.exit}
            out["n_sign_changes"] = s["sign"][0]
            out["min_abs_N_m"] = float(s["absn_min"])
            out["final_N_m"] = float(L["sing_N"])
            out["final_S5"] = float(L["sing_S5"])
            out["final_M_m2"] = float(L["sing_M"])
            out["rejected_by"] = {"controller": int(s["rejected"])}
            by_reason = {k[len("rejected_"):]: s["by_reason"][k] for k in sorted(s["by_reason"])}
            if by_reason:
                out["controller_rejected_by_reason"] = by_reason
            out["overruns"] = int(s["overruns"])
            out["compute_ns"] = s["compute_ns"].percentiles()
            out["faults"] = {"statuses_with_faults": s["faulted"], "mask": s["mask"],
                             "first_s": self.sec(s["first_fault"]) if s["first_fault"] is not None else None}
        else:
            for k in ("final_error_m", "time_to_1mm_s", "boundary_touches", "rejected", "overruns"):
                out[k] = None

        if self.n["timing"]:
            for key in ("compute_ns", "latency_ns", "lateness_ns"):
                if key in self.tm:
                    out[key] = self.tm[key].percentiles()
            if self.tm["overruns"] is not None:
                out["overruns"] = max(out.get("overruns") or 0, self.tm["overruns"])
        if log.has("plant_status"):
            ps, _ = M._cut(log.plant_status, log.seconds(log.plant_status["utime"]), until)
            if len(ps["utime"]):
                out["plant_status"] = {k: (v[-1].tolist() if getattr(v[-1], "ndim", 0) else
                                           v[-1].item() if hasattr(v[-1], "item") else v[-1])
                                       for k, v in ps.items() if k not in ("recv", "utime", "seq")}
                if "rejected" in ps:
                    out.setdefault("rejected_by", {})["plant"] = int(ps["rejected"][-1])
        if "rejected_by" in out:
            out["rejected"] = sum(out["rejected_by"].values())

        st, SL = self.st, self.last.get("state")
        if self.n["state"]:
            ut = np.concatenate([u for u, _ in st["tail"]])
            t = (ut - self.t0) / 1e6
            t_end = self.sec(SL["utime"])
            qd = np.concatenate([v for _, v in st["tail"]])[t > t_end - M.LAST_WINDOW_S]
            out["joint_speed_rms_last_1s_rad_s"] = float(np.sqrt(np.mean(np.sum(qd ** 2, axis=1))))
            out["joint_speed_rms_per_joint_last_1s_rad_s"] = [float(x) for x in np.sqrt(np.mean(qd ** 2, axis=0))]
            out["max_abs_qd4_last_1s_rad_s"] = float(np.abs(qd[:, 3]).max())
            out["max_abs_qd6_last_1s_rad_s"] = float(np.abs(qd[:, 5]).max())
            out["final_joints_rad"] = [float(x) for x in SL["position"]]
            out["max_abs_torque_applied_Nm"] = [float(x) for x in st["tau_max"]]
            out["state_seq_gaps"] = st["gaps"]
            out["state_seq_missing"] = st["missing"]
            out["state_seq_backwards"] = st["backwards"]
            out["state_repeats"] = st["repeats"]
            out["plant_flags"] = dict(st["flags"])
            out["plant_rejected_command_states"] = out["plant_flags"]["cmd_rejected"]
            out["states_unanswered"] = (st["seq"].size_without(self.cm["answered"]) if self.cm is not None
                                        else st["seq"].size())
        else:
            out["joint_speed_rms_last_1s_rad_s"] = None

        self._limit_figures(log, out)
        if self.n["status"] and lookup(log.config("controller") or {}, "trajectory.kind") not in (None, "none"):
            out["path"] = self._path_figures(until)

        out["messages"] = dict(sorted(log.counts.items()))
        if log.undecodable:
            out["undecodable"] = dict(sorted(log.undecodable.items()))
        if log.truncated_tail_bytes:
            out["truncated_tail_bytes"] = log.truncated_tail_bytes
        out["configs"] = {src: sum(1 for c in log.configs if c["source"] == src)
                          for src in sorted({c["source"] for c in log.configs})}
        dur = M.config_duration(log)
        if dur is not None:
            out["scenario_duration_s"] = dur
        ends_all = [log.end_seconds(t) for t in ("state", "status") if t in log.ends]
        out["log_end_s"] = float(max(ends_all)) if ends_all else 0.0
        return out

    def _limit_figures(self, log, out):
        st, cm, ss = self.st, self.cm, self.ss
        M.limit_figures(log, out, (cm["tau_max"] if cm else None, st["tau_max"] if st else None,
                                   st["vel_max"] if st else None),
                        (st["q_max"], st["q_min"]) if st and st["q_max"] is not None else None,
                        (ss["scale_min"], ss["scaled"], ss["infeasible"])
                        if ss and ss["scale_min"] is not None else None)

    def _path_figures(self, until):
        p = self.ss["path"]
        task, tool, reach, _ = self.assumed
        out = {}
        e = p["e"].values()
        out["tracking_error_max_m"], out["tracking_error_rms_m"] = M._stats(e)
        out["tracking_error_max_s"] = self.sec(p["e_max"][1]) if len(e) else None
        if task == "pose":
            th = p["th"].values()
            out["orientation_tracking_error_max_rad"], out["orientation_tracking_error_rms_rad"] = M._stats(th)
            out["orientation_tracking_error_max_s"] = self.sec(p["th_max"][1]) if len(th) else None
        if self.n["state"]:
            times = [self.sec(self.st["diverged_utime"])] if self.st["diverged_utime"] is not None else []
            if p["core_error"] is not None:
                times.append(self.sec(p["core_error"]))
            t_last = self.sec(self.last["state"]["utime"])
            if until is not None and t_last < until - 0.05:
                times.append(t_last)
            out["diverged_s"] = min(times) if times else None
        if reach is None or tool:
            return out
        r_cyl, r_sph = reach
        out["reach_cylinder_radius_m"], out["reach_sphere_radius_m"] = float(r_cyl), r_sph
        pe, where = p["pe"].values(), p["where"].values()
        out["projection_error_max_m"], out["projection_error_rms_m"] = M._stats(pe)
        away = where != 0
        out["out_of_reach_s"] = [self.sec(p["away_first"]), self.sec(p["away_last"])] if away.any() else None
        out["out_of_reach_fraction"] = float(away.mean()) if len(away) else 0.0
        out["projection_error_out_of_reach_max_m"], out["projection_error_out_of_reach_rms_m"] = M._stats(pe[away])
        band = (np.sqrt(r_cyl ** 2 + M.TOUCH_ENTER_M ** 2) - r_cyl, np.sqrt(r_cyl ** 2 + M.TOUCH_EXIT_M ** 2) - r_cyl)
        out["sphere_touch_band_m"] = {"enter": float(band[0]), "exit": float(band[1])}
        out["sphere_touches"] = p["sphere"][0]
        if away.any():
            kind = 2 if (where == 2).sum() >= (where == 1).sum() else 1
            first = p["sphere"][2] if kind == 2 else p["cyl_first"]
            out["out_of_reach_boundary"] = "sphere" if kind == 2 else "cylinder"
            out["first_touch_s"] = self.sec(first[1]) if first is not None else None
            after = away & (np.arange(len(away)) >= (first[0] if first is not None else len(away)))
            out["projection_error_after_touch_max_m"], out["projection_error_after_touch_rms_m"] = M._stats(pe[after])
            out["max_off_boundary_m"] = float(p["off_max"][kind]) if after.any() else None
            # the first status from which the tracking error stays below 1 mm, from the last out of reach on
            settle = p["settle"]
            if settle is None or settle[0] <= p["away_last_index"]:
                i, at = p["away_last_index"], p["away_last"]
            else:
                i, at = settle
            t = self.seconds(at)[0] if i < len(e) else None
            out["recovery_1mm_s"] = float(t - self.seconds(p["away_last"])[0]) if i < len(e) else None
        return out


def _sign_changes(values, count, last):
    """metrics.sign_changes carried across chunks: (changes, the last nonzero sign)."""
    s = np.sign(np.asarray(values, dtype=float))
    s = s[s != 0]
    if not len(s):
        return count, last
    if last is not None:
        s = np.r_[last, s]
    return count + int(np.count_nonzero(s[1:] != s[:-1])), s[-1]


class _Configs:
    """The configurations read so far, as much of a Log as robot.urdf_path needs."""

    def __init__(self, configs):
        self.configs = list(configs)

    def config(self, source):
        for c in reversed(self.configs):
            if c["source"] == source and c["data"] is not None:
                return c["data"]
        return None
