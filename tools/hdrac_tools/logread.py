"""Reading the log of an hdrac run: lcm.EventLog plus the generated Python types.

    log = read_log("out/example2-hdrac.lcmlog")
    log.state["velocity"]        # (n, 6) rad/s, one row per HDRAC_STATE in log order
    log.status_time()            # s from the log's first sample
"""
import json
import math
import os
import sys

import numpy as np
import yaml

from . import busrecv, channels
from .paths import ToolError, import_types

# Channel name (without prefix) -> name of the generated type.
CHANNEL_TYPES = channels.TYPES
# Table attribute of Log per channel.
TABLES = {channels.STATE: "state", channels.COMMAND: "command", channels.STATUS: "status",
          channels.TARGET: "target", channels.TIMING: "timing", channels.PLANT_STATUS: "plant_status"}

# Older layouts of a channel's type (same fields in the same order as the type had then, so the same
# fingerprint), tried in turn on a message the current type cannot decode; the fields they lack read as 0.
# Earlier layouts whose later fields were counters of things that did not exist yet (0 is their true value):
# a message in one is read into the current type, its later fields 0 (lcmtypes/legacy/).
ZERO_FILLED_TYPES = {channels.PLANT_STATUS: ("plant_status_2026_12_24_t",)}

DECODE_ERRORS = busrecv.DECODE_ERRORS

# A log this large (bytes) gets a progress bar on a terminal.
PROGRESS_MIN_BYTES = 4 << 20

# In lockstep utime is simulation time from 0; a value past this (about 11.6 days in µs) is wall time.
REALTIME_UTIME_FLOOR = 10**12


class NoHdracChannels(ToolError):
    pass


_NAMES_LONGEST_FIRST = sorted(CHANNEL_TYPES, key=len, reverse=True)
_SPLIT = {}  # channel -> split_channel(channel): a log holds a handful of channels, read once each


def split_channel(channel):
    """(prefix, name) when channel ends in an hdrac channel name, else None."""
    if channel in _SPLIT:
        return _SPLIT[channel]
    out = next(((channel[: -len(n)], n) for n in _NAMES_LONGEST_FIRST if channel.endswith(n)), None)
    if len(_SPLIT) < 4096:
        _SPLIT[channel] = out
    return out


class Progress:
    def __init__(self, label, total, stream=sys.stderr):
        force = os.environ.get("HDRAC_PROGRESS") == "1"
        self.on = force or (total >= PROGRESS_MIN_BYTES and stream.isatty())
        self.label, self.total, self.stream, self.shown = label, max(total, 1), stream, -1

    def update(self, done):
        if not self.on:
            return
        pct = int(100 * done / self.total)
        if pct != self.shown:
            self.shown = pct
            bar = "#" * (pct // 4) + "-" * (25 - pct // 4)
            self.stream.write(f"\rreading {self.label} [{bar}] {pct:3d}%")
            self.stream.flush()

    def close(self):
        if self.on:
            self.update(self.total)
            self.stream.write("\n")
            self.stream.flush()


def _stack(rows, dtype=float):
    return np.array(rows, dtype=dtype)


def _decode_config_text(text):
    """The config text is JSON (a subset of YAML); YAML is tried second so a YAML text works too."""
    try:
        return json.loads(text)
    except ValueError:
        pass
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError:
        return None
    return data if isinstance(data, dict) else None


def lookup(data, *paths):
    """The first present key path ("controller.scheme") in a nested dict, else None."""
    for path in paths:
        node = data
        for key in path.split("."):
            if not isinstance(node, dict) or key not in node:
                node = None
                break
            node = node[key]
        if node is not None:
            return node
    return None


class Log:
    """One run's messages, as numpy arrays per channel (rows in log order)."""

    def __init__(self, path, prefix):
        self.path = path
        self.prefix = prefix
        self.counts = {}           # every channel in the file -> message count
        self.undecodable = {}      # hdrac channel -> messages whose fingerprint did not match
        self.layouts = {}          # hdrac channel -> the earlier layout (LEGACY_TYPES) it was read with
        self.truncated_tail_bytes = 0  # bytes after the last whole event (a log cut off mid-event)
        self.state = {}
        self.command = {}
        self.status = {}
        self.target = {}
        self.timing = {}
        self.plant_status = {}
        self.configs = []          # dicts: utime, recv, source, text, data (parsed, or None)
        self.status_strings = {}   # scheme, variant, damping, task, limits of the last status
        self.thinned = {}          # table -> rows per bucket of its envelope (read_log(thin=...)), if thinned
        self.first_rows = {}       # thinned table -> its first row in log order (column -> value)
        self.last_rows = {}        # thinned table -> its last row in log order
        self.kept = {}             # thinned table -> the columns kept whole (Thinning.keep)
        self.ends = {}             # windowed table -> its last row in log order (read_log(window=...))
        self.sink = None           # what read_log(sink=...) gave this prefix's chunks to

    @property
    def label(self):
        return os.path.basename(self.path)

    # --- time ---------------------------------------------------------------------------------------
    @property
    def t0_utime(self):
        firsts = [self.first_rows[t]["utime"] if t in self.first_rows else d["utime"][0]
                  for t, d in (("state", self.state), ("status", self.status))
                  if t in self.first_rows or len(d.get("utime", ())) > 0]
        return int(min(firsts)) if firsts else 0

    def seconds(self, utime):
        return (np.asarray(utime, dtype=np.int64) - self.t0_utime) / 1e6

    def state_time(self):
        return self.seconds(self.state["utime"])

    def status_time(self):
        return self.seconds(self.status["utime"])

    def command_time(self):
        return self.seconds(self.command["utime"])

    def has(self, table):
        return len(getattr(self, table).get("utime", ())) > 0

    def end_seconds(self, table):
        """The time of the table's last row in the whole log (also when the table is windowed)."""
        last = self.ends[table]["utime"] if table in self.ends else getattr(self, table)["utime"][-1]
        return self.seconds([last])[0]

    def whole(self, table, key):
        """Column key of table with every row, also when the table is thinned (a column Thinning.keep kept)."""
        kept = self.kept.get(table, {})
        if table in self.thinned and key not in kept:
            raise ToolError(f"{self.path}: {table}.{key} is thinned")
        return kept[key] if key in kept else getattr(self, table)[key]

    def last_row(self, table):
        """The table's last row in log order, as columns of one row."""
        if table in self.last_rows:
            return {k: np.array([v], dtype=object if isinstance(v, str) else None)
                    for k, v in self.last_rows[table].items()}
        return {k: v[-1:] for k, v in getattr(self, table).items()}

    def first_row(self, table):
        if table in self.first_rows:
            return {k: np.array([v], dtype=object if isinstance(v, str) else None)
                    for k, v in self.first_rows[table].items()}
        return {k: v[:1] for k, v in getattr(self, table).items()}

    # --- configuration ------------------------------------------------------------------------------
    def config(self, source):
        """The parsed text of the last HDRAC_CONFIG from source ("controller" or "plant"), or None."""
        for c in reversed(self.configs):
            if c["source"] == source and c["data"] is not None:
                return c["data"]
        return None

    def unreadable(self):
        """unreadable_summary of this log (its undecodable payloads, foreign channels, cut tail), or None."""
        return unreadable_summary(self.label, self.undecodable, foreign_channels(self.counts),
                                  self.truncated_tail_bytes)

    def describe(self):
        """scheme, variant, damping, task, name, mode: from HDRAC_CONFIG, else from the status strings."""
        ctl = self.config("controller") or {}
        plant = self.config("plant") or {}
        out = {}
        for key in ("scheme", "variant", "damping", "task"):
            out[key] = lookup(ctl, "controller." + key, key) or self.status_strings.get(key) or None
        out["limits"] = lookup(ctl, "controller.limits") or self.status_strings.get("limits") or "ignore"
        enforce = lookup(plant, "plant.enforce_torque_limits")
        out["actuators"] = "real" if enforce is True else "ideal"
        out["name"] = lookup(ctl, "name") or lookup(plant, "name")
        mode = lookup(ctl, "mode") or lookup(plant, "mode")
        if mode is None and "plant_status" in self.ends:  # the plant's status windowed: its last row
            mode = self.ends["plant_status"].get("mode") or None
        elif mode is None and len(self.plant_status.get("mode", ())):
            mode = self.plant_status["mode"][-1] or None
        if mode is None:
            for cfg in (ctl, plant):
                rt = lookup(cfg, "realtime")
                ls = lookup(cfg, "lockstep")
                if isinstance(rt, bool):
                    mode = "realtime" if rt else "lockstep"
                elif isinstance(ls, bool):
                    mode = "lockstep" if ls else "realtime"
                if mode:
                    break
        if mode is None and self.t0_utime >= REALTIME_UTIME_FLOOR:
            mode = "realtime"
        out["mode"] = mode or "lockstep"
        period = lookup(ctl, "controller.period", "period")
        out["period"] = float(period) if isinstance(period, (int, float)) else None
        return out


def unreadable_summary(label, undecodable, foreign, truncated_bytes, undecodable_what="undecodable payloads"):
    """One line naming what of a log no tool could read, by kind and channel, or None when there was none:
    undecodable: {channel: payloads no type decoded}; foreign: {channel: events on a channel no hdrac type
    names}; truncated_bytes: the bytes of a last event cut short."""
    def part(counts, what):
        total = sum(counts.values())
        return f"{total} {what} (" + ", ".join(f"{c} {n}" for c, n in sorted(counts.items())) + ")"
    parts = []
    if undecodable:
        parts.append(part(undecodable, undecodable_what))
    if foreign:
        parts.append(part(foreign, "events on channels no hdrac type names"))
    if truncated_bytes:
        parts.append(f"the last event cut short ({truncated_bytes} bytes after the last whole one, not read)")
    return f"{label}: " + "; ".join(parts) if parts else None


def report_unreadable(log, tool, stream=None):
    """Prints log.unreadable() on stderr as one line of the tool's, if the log held anything unreadable."""
    line = log.unreadable()
    if line:
        print(f"hdrac {tool}: {line}", file=stream or sys.stderr)


def foreign_channels(counts):
    """{channel: events} of the channels that end in no hdrac channel name."""
    return {c: n for c, n in counts.items() if split_channel(c) is None}


def _select_prefix(path, found, prefix):
    prefixes = sorted(found)
    if prefix is not None:
        if prefix not in found:
            seen = ", ".join(repr(p) for p in prefixes) or "none"
            raise NoHdracChannels(f"{path}: no hdrac channels with prefix {prefix!r} (prefixes seen: {seen})")
        return prefix
    if len(prefixes) > 1:
        raise ToolError(f"{path}: hdrac channels under several prefixes ({', '.join(repr(p) for p in prefixes)}); "
                        f"choose one with --channel-prefix")
    return prefixes[0]


def events(path, progress_label=None, tail=None):
    """Every event of an LCM log in file order (lcm.EventLog events: channel, timestamp µs, data), with
    one-line errors for a missing, unreadable or corrupt file. A last event cut short ends the reading;
    its bytes go to tail["truncated_bytes"] when tail is a dict."""
    import lcm
    for tup in event_tuples(path, progress_label, tail):
        yield lcm.Event(*tup)


def event_tuples(path, progress_label=None, tail=None):
    """events(), as the tuples (event number, timestamp µs, channel, data) LCM's reader gives, without an
    lcm.Event made of each (for the tools that read every event of a long log)."""
    import lcm
    if not os.path.isfile(path):
        raise ToolError(f"{path}: no such log file")
    try:
        ev_log = lcm.EventLog(path, "r")
    except (IOError, OSError, ValueError) as e:
        raise ToolError(f"{path}: cannot open as an LCM log ({e})")
    progress = Progress(progress_label or os.path.basename(path), ev_log.size())
    raw = getattr(ev_log, "c_eventlog", None)
    read = raw.read_next_event if raw is not None else (
        lambda: (lambda e: (e.eventnum, e.timestamp, e.channel, e.data) if e is not None else None)(
            ev_log.read_next_event()))
    tell = raw.ftell if raw is not None else ev_log.tell
    n = end = 0  # end: the file offset after the last whole event
    try:
        while True:
            try:
                tup = read()
            except (IOError, OSError, ValueError) as e:
                raise ToolError(f"{path}: corrupt LCM log after {n} events ({e})")
            if not tup:
                if tail is not None:
                    tail["truncated_bytes"] = max(0, ev_log.size() - end)
                break
            if tail is not None:
                end = tell()
            n += 1
            yield tup
            if progress.on and n % 2000 == 0:
                progress.update(tell())
    finally:
        progress.close()
        ev_log.close()


class Thinning:
    """How read_log(thin=...) reduces its tables as it reads them, so memory does not grow with the log: the
    rows of each table (in log order) fall into at most 2 * buckets buckets of equal row count, doubled in width
    whenever they would be more, and each bucket keeps the minimum and the maximum of every numeric column
    (NaN ignored) and the last value of every string. A table comes out as one row per bucket of one row (so
    a table of at most `buckets` rows comes out unchanged) and two per wider bucket: its minima, then its
    maxima. Every extreme of every column survives.

    derive(log, table, columns) -> {name: column}: columns computed on each chunk of whole rows before they
    are reduced (a series that is not a column's envelope, such as a norm of a difference); log holds the
    HDRAC_CONFIG read so far. keep: {table: [column]}, or keep(log, table) -> [column]: columns kept whole
    (Log.whole).

    sample True: the buckets are equal spans of utime (from the first utime read, doubled in width as above),
    and each keeps its row of the largest utime, whole: a table comes out as at most 2 * buckets of its own
    rows in utime order. Tables sampled alike line up: the last row of one table at or before a row of
    another (by utime) is the one the whole tables give, unless a row of the first in the same span is later
    than every row of the second there."""

    def __init__(self, buckets, derive=None, keep=None, sample=False):
        if buckets < 1:
            raise ToolError("the thinning needs at least one bucket")
        self.buckets, self.derive, self.keep, self.sample = int(buckets), derive, keep or {}, sample


class Window:
    """What read_log(window=...) keeps of a table: the rows whose time is at most `seconds` after the log's
    first HDRAC_STATE or HDRAC_STATUS (Log.seconds(utime) <= seconds + 1e-12, as metrics cuts them): a run's
    window, not its whole log. The first rows in log order are the first the tables keep, so t0_utime is the
    whole log's. Until both a state and a status are read, that first time is not known: every row is kept
    until one of them is, then those up to SLACK_US beyond `seconds` after it. seconds None: every row (the
    window is the log). Of each table the last row of the whole log is noted (Log.ends). Of a table
    in `last`, only its last row within the window (by Log.seconds(utime) <= seconds + 1e-12, once the first
    state and the first status are read and the log's first time with them) and the rows after it.

    from_config(data) -> seconds: the seconds are those of the first controller's HDRAC_CONFIG read (its
    parsed text); until it is read, every row is kept. (Whoever reads so checks them against the log's last
    configuration.)

    settle_rows: a log may lack a controller configuration, a state or a status. Once a prefix's tables have
    given that many rows while the window still waits for one of them, it settles on what the log has said:
    no configuration, the seconds None (what metrics takes without one); no state or no status, the first
    time that of the first of them read (0 without either, as Log.t0_utime). When the log says otherwise
    later (a controller configuration stating seconds, a first state or status that moves the first time of
    a window with seconds), `contradicted` says how: what was cut by the settled window is not the log's
    window, and the log must be read again, with `firsts` (prefix -> the log's first times, as the first
    reading's `first`: taken as whole) and the seconds it learned.
    """

    SLACK_US = 1000

    def __init__(self, seconds=None, last=(), from_config=None, settle_rows=None, firsts=None):
        self.from_config = from_config
        self.known = from_config is None   # the seconds are set
        self.last = set(last)
        self.first = {p: dict(f) for p, f in (firsts or {}).items()}  # prefix -> {"state"/"status": utime}
        self.whole = set(self.first)       # prefixes whose first time is the log's (firsts, or settled)
        self.settle_rows = settle_rows
        self.waited = {}                   # prefix -> rows read while the window waited
        self.settled_end = False           # the seconds are None for want of a configuration
        self.contradicted = None
        self._set(seconds)

    def _set(self, seconds):
        if seconds is not None and not seconds >= 0:
            raise ToolError(f"a window of {seconds} s")
        self.seconds = seconds
        self.span_us = int(math.ceil(seconds * 1e6)) + self.SLACK_US if seconds is not None else None

    def note_config(self, entry):
        """An HDRAC_CONFIG read (_config_entry): the first controller's sets the seconds (from_config)."""
        if entry["source"] != "controller" or entry["data"] is None:
            return
        if not self.known:
            self._set(self.from_config(entry["data"]))
            self.known = True
        elif self.settled_end:
            self.settled_end = False
            seconds = self.from_config(entry["data"])
            if seconds is not None and self.contradicted is None:
                self.contradicted = f"a controller configuration stating {seconds} s after {self.settle_rows} rows"

    def t0(self, prefix):
        """The utime of the log's first time for prefix, None while not known."""
        firsts = self.first.get(prefix, {})
        if len(firsts) == 2 or prefix in self.whole:
            return min(firsts.values()) if firsts else 0
        return None

    def _note_first(self, prefix, table, utime):
        firsts = self.first.setdefault(prefix, {})
        if table not in ("state", "status") or table in firsts or not len(utime):
            return
        before = self.t0(prefix)
        firsts[table] = int(utime[0])
        if (prefix in self.whole and self.seconds is not None and self.contradicted is None
                and min(firsts.values()) != before):
            self.contradicted = f"the first {table} after {self.settle_rows} rows moves the log's first time"

    def _wait(self, prefix, n):
        """Counts n rows read while the window waits; settles it after settle_rows."""
        if self.settle_rows is None or (self.known and self.t0(prefix) is not None):
            return
        self.waited[prefix] = self.waited.get(prefix, 0) + n
        if self.waited[prefix] < self.settle_rows:
            return
        if not self.known:
            self._set(None)
            self.known = self.settled_end = True
        self.whole.add(prefix)

    def last_inside(self, prefix, utime):
        """The position in a chunk of its last row within the window, -1 if none, None while not known."""
        if not self.known:
            return None
        if self.seconds is None:
            return len(utime) - 1
        t0 = self.t0(prefix)
        if t0 is None:
            return None
        inside = np.flatnonzero(self._inside(t0, utime))
        return int(inside[-1]) if len(inside) else -1

    def keep(self, prefix, table, utime):
        """The rows of a chunk (in log order, the first chunk of its table first) to keep: a bool mask, or
        None for all."""
        self._note_first(prefix, table, utime)
        self._wait(prefix, len(utime))
        firsts = self.first[prefix]
        if not firsts or not self.known or self.seconds is None:
            return None
        t0 = self.t0(prefix)
        if t0 is not None:  # the log's first time known: exactly the rows a cut at `seconds` keeps
            keep = self._inside(t0, utime)
        else:
            keep = utime <= min(firsts.values()) + self.span_us
        return None if keep.all() else keep

    def _inside(self, t0, utime):
        t = (np.asarray(utime, dtype=np.int64) - t0) / 1e6  # as Log.seconds
        return t <= self.seconds + 1e-12


def _config_entry(cls, recv, data):
    m = cls.decode(data)
    return {"utime": m.utime, "recv": recv, "source": m.source, "text": m.text, "data": _decode_config_text(m.text)}


# Earlier layouts of a table's message (lcmtypes/legacy/), by channel: a log whose first message on the
# channel has one of their fingerprints is read with that layout (its table lacks the later fields).
LEGACY_TYPES = {channels.STATUS: ("controller_status_2026_12_17_t", "controller_status_2026_12_24a_t",
                                  "controller_status_2026_12_24b_t", "controller_status_2026_12_25_t")}
_LEGACY = {}


def _zero_filled_classes(name):
    """The classes of ZERO_FILLED_TYPES[name] (those generated)."""
    import importlib
    out = []
    for type_name in ZERO_FILLED_TYPES.get(name, ()):
        try:
            out.append(getattr(importlib.import_module(f"hdrac_legacy.{type_name}"), type_name))
        except ImportError:
            pass
    return out


def _legacy_class(name, data):
    """The earlier layout of channel name whose fingerprint data starts with, or None."""
    if name not in LEGACY_TYPES:
        return None
    if name not in _LEGACY:
        import importlib
        found = {}
        for type_name in LEGACY_TYPES[name]:
            try:
                cls = getattr(importlib.import_module(f"hdrac_legacy.{type_name}"), type_name)
            except ImportError:
                continue
            found[cls._get_packed_fingerprint()] = cls
        _LEGACY[name] = found
    return _LEGACY[name].get(bytes(data[:8]))


def read_log(path, prefix=None, progress_label=None, thin=None, columns=None, window=None, tables=True, sink=None):
    """Reads a log. prefix None: the one channel prefix found in the log (error if several). The tables are
    decoded as the log is read, a chunk of payloads at a time (_Columns), so memory holds the columns, not
    a Python object per message. thin: a Thinning, for tables reduced to their envelopes as they are read.
    columns: {table: names}: of those tables only these columns (and utime, recv) are kept; the others whole.
    window: a Window, for tables cut to a run's window as they are read (Log.ends: their last rows, every
    column; status_strings come from it).
    tables False: only the counts and the configurations are read (the tables come out empty).
    sink (with a window): sink(prefix) -> an object whose add(table, columns) takes each windowed chunk of the
    prefix's tables in log order (but those of window.last) instead of the table, and whose
    note_config(entry) takes each HDRAC_CONFIG as it is read; the table comes out empty, Log.sink is the
    chosen prefix's."""
    types = import_types()
    counts = {}
    only = columns
    columns = {}  # (prefix, name) -> _Columns of a table channel
    configs = {}  # (prefix, name) -> [(logger timestamp µs, payload)] of HDRAC_CONFIG (a few per run)
    partial = {}  # prefix -> Log holding the configs read so far (for thin.derive)
    tail = {}
    skipped = set()  # prefixes of the table channels not read (tables False)
    sinks = {}  # prefix -> sink(prefix)
    if sink is not None and window is None:
        raise ToolError("read_log(sink=...) needs a window")

    def sink_of(p):
        if p not in sinks:
            sinks[p] = sink(p)
        return sinks[p]
    route = {}  # channel -> the add of its table's _Columns, once it has one
    for _, timestamp, channel, data in event_tuples(path, progress_label, tail):
        counts[channel] = counts.get(channel, 0) + 1
        add = route.get(channel)
        if add is not None:
            add(timestamp, data)
            continue
        split = split_channel(channel)
        if split is None:
            continue
        if split[1] in TABLES and not tables:
            skipped.add(split[0])
        elif split[1] in TABLES:
            col = columns.get(split)
            if col is None:
                envelope = None
                if thin is not None:
                    p = partial.setdefault(split[0], Log(path, split[0]))
                    envelope = _Envelope(thin, TABLES[split[1]], p)
                cls = getattr(types, CHANNEL_TYPES[split[1]], None)
                if cls is not None and bytes(data[:8]) != cls._get_packed_fingerprint():
                    cls = _legacy_class(split[1], data) or cls
                col = columns[split] = _Columns(cls, path, channel, envelope, (only or {}).get(TABLES[split[1]]),
                                                _zero_filled_classes(split[1]), window, (split[0], TABLES[split[1]]),
                                                sink_of(split[0]) if sink is not None else None)
            route[channel] = col.add
            col.add(timestamp, data)
        else:
            configs.setdefault(split, []).append((timestamp, data))
            if (window is not None and (not window.known or window.settled_end)
                    and split[1] == channels.CONFIG and hasattr(types, CHANNEL_TYPES[split[1]])):
                try:
                    window.note_config(_config_entry(getattr(types, CHANNEL_TYPES[split[1]]), timestamp, data))
                except DECODE_ERRORS:
                    pass
            if sink is not None and split[1] == channels.CONFIG and hasattr(types, CHANNEL_TYPES[split[1]]):
                try:
                    sink_of(split[0]).note_config(_config_entry(getattr(types, CHANNEL_TYPES[split[1]]), timestamp,
                                                                data))
                except DECODE_ERRORS:
                    pass
            if thin is not None and split[1] == channels.CONFIG and hasattr(types, CHANNEL_TYPES[split[1]]):
                try:
                    partial.setdefault(split[0], Log(path, split[0])).configs.append(
                        _config_entry(getattr(types, CHANNEL_TYPES[split[1]]), timestamp, data))
                except DECODE_ERRORS:
                    pass

    found = {p for p, _ in columns} | {p for p, _ in configs} | skipped
    if not found:
        seen = f"channels: {', '.join(sorted(counts))}" if counts else "the log is empty"
        raise NoHdracChannels(f"{path}: no hdrac channels (HDRAC_STATE, HDRAC_STATUS, ...) in this log "
                              f"({seen})")
    prefix = _select_prefix(path, found, prefix)

    log = partial.get(prefix) or Log(path, prefix)  # the Log thin.derive saw, with what it noted
    configs_read = []  # log.configs once every table is finished: the last chunks' derive still sees the noted ones
    log.counts = counts
    log.truncated_tail_bytes = tail.get("truncated_bytes", 0)
    log.sink = sinks.get(prefix)
    for name, type_name in CHANNEL_TYPES.items():
        cls = getattr(types, type_name, None)
        if name in TABLES:
            col = columns.get((prefix, name)) or _Columns(cls, path, prefix + name)
            table, bad = col.finish()
            setattr(log, TABLES[name], table)
            if col.cls is not None and col.cls is not cls:
                log.layouts[prefix + name] = col.cls.__name__
            if bad:
                log.undecodable[prefix + name] = bad
            if col.tail is not None:
                log.ends[TABLES[name]] = col.tail
            if col.envelope is not None:
                env = col.envelope
                log.thinned[TABLES[name]] = env.width
                log.kept[TABLES[name]] = env.kept_columns()
                if env.first is not None:
                    log.first_rows[TABLES[name]], log.last_rows[TABLES[name]] = env.first, env.last
            continue
        for recv, data in configs.get((prefix, name), ()) if cls is not None else ():
            try:
                m = cls.decode(data)
            except DECODE_ERRORS:
                log.undecodable[prefix + name] = log.undecodable.get(prefix + name, 0) + 1
                continue
            if name == channels.CONFIG:
                configs_read.append(_config_entry(cls, recv, data))
    log.configs = configs_read
    if log.has("status") or "status" in log.ends:  # (a windowed table may keep none of its rows)
        last = log.ends.get("status") or {k: v[-1] for k, v in log.status.items()}
        log.status_strings = {k: last[k] if k in last else None
                              for k in ("scheme", "variant", "damping", "task", "limits")}
    return log


_NUMERIC = {"int8_t": np.int64, "int16_t": np.int64, "int32_t": np.int64, "int64_t": np.int64,
            "byte": np.int64, "boolean": bool, "float": float, "double": float}


def _table(path, channel, cls, msgs):
    """Columns of one channel, from the generated type's field list: numbers as 1-D arrays, arrays of
    numbers as (n, k) arrays, strings as object arrays; recv is the logger's receive time (µs)."""
    out = {"recv": _stack([r for r, _ in msgs], np.int64)}
    if cls is None:
        return out
    for field, typename, dims in zip(cls.__slots__, cls.__typenames__, cls.__dimensions__):
        values = [getattr(m, field) for _, m in msgs]
        if typename == "string" and dims is None:
            out[field] = np.array(values, dtype=object)
        elif typename not in _NUMERIC:
            continue
        elif dims is None:
            out[field] = _stack(values, _NUMERIC[typename])
        elif len(dims) == 1:
            widths = {len(v) for v in values}
            if len(widths) > 1:
                raise ToolError(f"{path}: {channel}.{field} changes size within the log ({sorted(widths)})")
            width = widths.pop() if widths else 0
            out[field] = _stack([list(v) for v in values], _NUMERIC[typename]).reshape(len(values), width)
    return out


# The LCM encoding of each primitive, big-endian (an LCM boolean is one byte, 0 or 1).
_WIRE = {"int8_t": ">i1", "int16_t": ">i2", "int32_t": ">i4", "int64_t": ">i8", "byte": "u1", "boolean": ">i1",
         "float": ">f4", "double": ">f8"}
CHUNK = 4096  # payloads of one length decoded at a time


def _layout(cls, m):
    """The numpy dtype of cls's encoding (its fingerprint, then each field) for messages shaped like the
    decoded message m (its strings' lengths and its arrays' widths), or None when a field is not a number, a
    string or a 1-D array of numbers."""
    fields = [("_fingerprint", "V8")]
    for field, typename, dims in zip(cls.__slots__, cls.__typenames__, cls.__dimensions__):
        if typename == "string" and dims is None:
            fields += [("_len_" + field, ">u4"), (field, f"V{len(getattr(m, field).encode('utf-8')) + 1}")]
        elif typename not in _WIRE:
            return None
        elif dims is None:
            fields.append((field, _WIRE[typename]))
        elif len(dims) == 1:
            fields.append((field, _WIRE[typename], (len(getattr(m, field)),)))
        else:
            return None
    return np.dtype(fields)


class _Columns:
    """One channel's payloads turned into columns as they come. Payloads of one length share a layout
    (_layout of the first of them that the generated decoder reads); CHUNK of them at a time are laid over
    it with numpy and checked: the fingerprint, every string's length and NUL, every array's count field,
    and the first and last rows against the generated decoder. A chunk that fails a check is decoded
    message by message with the generated decoder, as the columns' reference. The same columns as _table
    over every message, in log order."""

    def __init__(self, cls, path, channel, envelope=None, only=None, legacy=(), window=None, where=None, sink=None):
        self.cls, self.path, self.channel, self.legacy = cls, path, channel, legacy
        self.sink = sink if sink is not None and where[1] not in window.last else None
        # window: a Window, where: (prefix, table); the chunks then go in log order (a payload of another
        # length flushes the one pending), and the last row of every chunk is noted in self.tail
        self.window, self.where, self.tail, self.tail_index = window, where, None, -1
        self.only = None if only is None else set(only) | {"utime", "recv", "_index"}
        self.envelope = envelope  # an _Envelope takes the chunks instead of the columns
        self.n = 0
        self.pending = {}  # payload length -> ([index], [recv], [payload])
        self.layouts = {}  # payload length -> dtype, or None (decode message by message)
        self.cols = {}     # field -> column with room to grow (rows beyond self.rows unused)
        self.rows = 0
        self.undecodable = 0

    def add(self, recv, data):
        length = len(data)
        p = self.pending.get(length)
        if p is None:
            if self.window is not None and self.pending:
                for pending in list(self.pending):
                    self._flush(pending)
            p = self.pending[length] = ([], [], [])
        index, recvs, payloads = p
        index.append(self.n)
        recvs.append(recv)
        payloads.append(data)
        self.n += 1
        if len(index) >= CHUNK:
            self._flush(length)

    def _flush(self, length):
        idx, recv, data = self.pending.pop(length)
        cols = self._columns(length, recv, data) if self.cls is not None else None
        if cols is None:
            good, msgs = [], []
            for i, r, d in zip(idx, recv, data):
                try:
                    m = self.cls.decode(d) if self.cls is not None else None
                except DECODE_ERRORS:
                    m = self._legacy(d)
                    if m is None:
                        self.undecodable += 1
                        continue
                if m is not None:
                    good.append(i)
                    msgs.append((r, m))
            idx, cols = good, (_table(self.path, self.channel, self.cls, msgs) if self.cls is not None
                               else {"recv": np.array(recv, np.int64)})
        cols["_index"] = np.asarray(idx, dtype=np.int64)
        self._append(cols)

    def _legacy(self, data):
        """data decoded by an older layout into the current type (its other fields 0), or None."""
        for old in self.legacy:
            try:
                o = old.decode(data)
            except DECODE_ERRORS:
                continue
            m = self.cls()
            for field in old.__slots__:
                setattr(m, field, getattr(o, field))
            return m
        return None

    def _append(self, cols):
        """Adds a chunk's rows. The columns grow in place (ndarray.resize: realloc, which moves a large block
        by remapping it), so the peak is about the columns' own size, not twice it."""
        n = len(cols["_index"])
        if not n:
            return
        if self.window is not None and cols["_index"][-1] > self.tail_index:  # every column, kept or not
            self.tail_index, self.tail = int(cols["_index"][-1]), _row(cols, -1)
        if self.only is not None:
            cols = {k: v for k, v in cols.items() if k in self.only}
        if self.window is not None:
            keep = self.window.keep(*self.where, cols["utime"])
            if keep is not None:
                cols = {k: v[keep] for k, v in cols.items()}
                n = len(cols["_index"])
                if not n:
                    return
            if self.where[1] in self.window.last:
                j = self.window.last_inside(self.where[0], cols["utime"])
                if j is not None and j >= 0:  # the rows before it are not the last inside: dropped
                    self.rows = 0
                    cols = {k: v[j:] for k, v in cols.items()}
                    n = len(cols["_index"])
        if self.envelope is not None:
            if self.cls is not None:
                self.envelope.add(cols)
            return
        if self.sink is not None:
            if self.cls is not None:
                self.sink.add(self.where[1], cols)
            return
        end = self.rows + n
        for key, part in cols.items():
            col = self.cols.get(key)
            if col is None:
                col = self.cols[key] = np.empty((max(end, CHUNK),) + part.shape[1:], dtype=part.dtype)
            elif col.shape[1:] != part.shape[1:]:
                widths = sorted({col.shape[1], part.shape[1]})
                raise ToolError(f"{self.path}: {self.channel}.{key} changes size within the log ({widths})")
            elif len(col) < end:  # an eighth more: realloc remaps rather than copies, so growing often is cheap
                col.resize((max(end, len(col) + len(col) // 8),) + col.shape[1:], refcheck=False)
            col[self.rows:end] = part
        self.rows = end

    def _columns(self, length, recv, data):
        """The chunk's columns by its layout, or None when a row does not fit it."""
        cls = self.cls
        if length not in self.layouts:
            self.layouts[length] = None
            for d in data:  # the layout of the first payload of this length that decodes
                try:
                    m = cls.decode(d)
                except DECODE_ERRORS:
                    continue
                lay = _layout(cls, m)
                self.layouts[length] = lay if lay is not None and lay.itemsize == length else None
                break
        lay = self.layouts[length]
        if lay is None:
            return None
        rows = np.frombuffer(b"".join(data), dtype=lay)
        if not (rows["_fingerprint"] == np.frombuffer(cls._get_packed_fingerprint(), dtype="V8")[0]).all():
            return None
        out = {"recv": np.asarray(recv, dtype=np.int64)}
        for field, typename, dims in zip(cls.__slots__, cls.__typenames__, cls.__dimensions__):
            col = rows[field]
            if typename == "string":
                width = lay[field].itemsize
                col = np.ascontiguousarray(col)
                raw = col.view(f"S{width}")
                if not ((rows["_len_" + field] == width).all() and (col.view(np.uint8).reshape(len(rows), width)[:, -1] == 0).all()):
                    return None
                # a run repeats its few names: each distinct one decoded once, the rows share its str
                names, which = np.unique(raw, return_inverse=True)
                out[field] = np.array([n.decode("utf-8", "replace") for n in names.tolist()], dtype=object)[which]
            elif dims is None:
                out[field] = col.astype(_NUMERIC[typename]) if typename != "boolean" else col != 0
            else:
                out[field] = (col.astype(_NUMERIC[typename]) if typename != "boolean" else col != 0).reshape(len(rows), -1)
                count = dims[0]
                if isinstance(count, str) and not (rows[count] == out[field].shape[1]).all():
                    return None
        for k in (0, len(rows) - 1):  # the generated decoder agrees, to the bit
            try:
                m = cls.decode(data[k])
            except DECODE_ERRORS:
                return None
            for field in cls.__slots__:
                if field not in out:
                    continue
                if out[field].dtype == object:
                    if out[field][k] != getattr(m, field):
                        return None
                    continue
                a, b = np.asarray(out[field][k]), np.asarray(getattr(m, field), dtype=out[field].dtype)
                if a.shape != b.shape or a.tobytes() != b.tobytes():
                    return None
        return out

    def finish(self):
        """(columns in log order, undecodable messages)."""
        for length in list(self.pending):
            self._flush(length)
        if self.envelope is not None and self.cls is not None and self.envelope.rows:
            return self.envelope.finish(), self.undecodable
        if self.cls is None or not self.rows:
            return _table(self.path, self.channel, self.cls, []), self.undecodable
        index = self.cols.pop("_index")[: self.rows]
        order = None if (np.diff(index) > 0).all() else np.argsort(index, kind="stable")
        out = {}
        for key in list(self.cols):
            col = self.cols.pop(key)
            col.resize((self.rows,) + col.shape[1:], refcheck=False)  # gives back the room left
            out[key] = col if order is None else col[order]
        return out, self.undecodable


def _row(cols, k):
    """Row k of a chunk's columns, copied out of it."""
    return {key: v[k] if v.dtype == object else np.array(v[k]) for key, v in cols.items()}


class _Envelope:
    """One table's envelope per bucket of rows (Thinning), accumulated chunk by chunk."""

    def __init__(self, thin, table, log):
        self.thin, self.table, self.log = thin, table, log
        self.size = 2 * thin.buckets
        self.width = 1                                 # rows (log indices) per bucket
        self.count = np.zeros(self.size, np.int64)     # rows in each bucket
        self.newest = np.full(self.size, -1, np.int64)  # log index of each bucket's last row
        self.lo, self.hi = {}, {}                      # column -> per-bucket minima, maxima (strings: last)
        self.first = self.last = None                  # first and last row in log order
        self.first_index, self.last_index = None, -1
        self.kept = {}                                 # column -> [(indices, values)]
        self.rows = 0
        if thin.sample:   # per span: newest is its row's utime, count its row's log index (-1: none yet)
            self.newest = np.full(self.size, np.iinfo(np.int64).min, np.int64)
            self.count = np.full(self.size, -1, np.int64)

    @staticmethod
    def _start(col, size, low):
        shape = (size,) + col.shape[1:]
        if col.dtype == object:
            return np.full(shape, None, dtype=object)
        if col.dtype.kind == "f":
            return np.full(shape, np.nan, dtype=col.dtype)
        if col.dtype.kind == "b":
            return np.full(shape, low, dtype=bool)
        info = np.iinfo(col.dtype)
        return np.full(shape, info.max if low else info.min, dtype=col.dtype)

    def _merge(self):
        """Buckets twice as wide: each pair of neighbours becomes one."""
        half = self.size // 2
        later = self.newest[1::2] > self.newest[0::2]
        for key in self.lo:
            lo, hi = self.lo[key], self.hi[key]
            if lo.dtype == object:
                lo[:half] = np.where(later, lo[1::2], lo[0::2])
                lo[half:] = None
                continue
            fmin, fmax = (np.fmin, np.fmax) if lo.dtype.kind == "f" else (np.minimum, np.maximum)
            lo[:half] = fmin(lo[0::2], lo[1::2])
            hi[:half] = fmax(hi[0::2], hi[1::2])
            lo[half:] = self._start(lo, 1, True)[0]
            hi[half:] = self._start(hi, 1, False)[0]
        self.count[:half] = self.count[0::2] + self.count[1::2]
        self.count[half:] = 0
        self.newest[:half] = np.maximum(self.newest[0::2], self.newest[1::2])
        self.newest[half:] = -1
        self.width *= 2

    def add(self, cols):
        if self.thin.sample:
            return self._sample(cols)
        idx = cols.pop("_index")
        if self.thin.derive is not None:
            cols.update(self.thin.derive(self.log, self.table, cols))
        keep = self.thin.keep(self.log, self.table) if callable(self.thin.keep) else self.thin.keep.get(self.table, ())
        for key in keep:
            if key in cols:
                self.kept.setdefault(key, []).append((idx, np.array(cols[key])))
        if self.first_index is None or idx[0] < self.first_index:
            self.first_index, self.first = int(idx[0]), _row(cols, 0)
        if idx[-1] > self.last_index:
            self.last_index, self.last = int(idx[-1]), _row(cols, -1)
        self.rows += len(idx)
        while idx[-1] // self.width >= self.size:
            self._merge()
        b = idx // self.width
        starts = np.flatnonzero(np.r_[True, b[1:] != b[:-1]])
        ends = np.r_[starts[1:], len(b)] - 1
        ub = b[starts]
        self.count[ub] += ends - starts + 1
        newer = idx[ends] > self.newest[ub]
        for key, v in cols.items():
            v = np.asarray(v)
            if key not in self.lo:
                self.lo[key] = self._start(v, self.size, True)
                self.hi[key] = self.lo[key] if v.dtype == object else self._start(v, self.size, False)
            lo, hi = self.lo[key], self.hi[key]
            if v.dtype == object:
                lo[ub[newer]] = v[ends[newer]]
                continue
            if v.dtype.kind == "f":
                lo[ub] = np.fmin(lo[ub], np.fmin.reduceat(v, starts, axis=0))
                hi[ub] = np.fmax(hi[ub], np.fmax.reduceat(v, starts, axis=0))
            else:
                lo[ub] = np.minimum(lo[ub], np.minimum.reduceat(v, starts, axis=0))
                hi[ub] = np.maximum(hi[ub], np.maximum.reduceat(v, starts, axis=0))
        self.newest[ub[newer]] = idx[ends[newer]]

    def _sample(self, cols):
        idx = cols.pop("_index")
        ut = np.asarray(cols["utime"], dtype=np.int64)
        if self.first_index is None:
            self.t0 = int(ut.min())
        if self.first_index is None or idx[0] < self.first_index:
            self.first_index, self.first = int(idx[0]), _row(cols, 0)
        if idx[-1] > self.last_index:
            self.last_index, self.last = int(idx[-1]), _row(cols, -1)
        self.rows += len(idx)
        rel = np.maximum(ut - self.t0, 0)
        while rel.max() // self.width >= self.size:
            self._merge_sample()
        b = rel // self.width
        order = np.lexsort((idx, ut, b))          # by bucket, then utime, then log order
        last = order[np.r_[b[order][1:] != b[order][:-1], True]]   # each bucket's latest row
        ub = b[last]
        better = (ut[last] > self.newest[ub]) | ((ut[last] == self.newest[ub]) & (idx[last] > self.count[ub]))
        rows, ub = last[better], ub[better]
        for key, v in cols.items():
            v = np.asarray(v)
            if key not in self.lo:
                self.lo[key] = self._start(v, self.size, True)
            self.lo[key][ub] = v[rows]
        self.newest[ub] = ut[rows]
        self.count[ub] = idx[rows]

    def _merge_sample(self):
        """Spans twice as wide: each pair keeps its later row (newest: its utime; count: its log index)."""
        half = self.size // 2
        a, b = self.newest[0::2], self.newest[1::2]
        later = (b > a) | ((b == a) & (self.count[1::2] > self.count[0::2]))
        for key, col in self.lo.items():
            col[:half] = np.where(later.reshape((-1,) + (1,) * (col.ndim - 1)), col[1::2], col[0::2])
            col[half:] = self._start(col, 1, True)[0]
        self.newest[:half] = np.where(later, b, a)
        self.count[:half] = np.where(later, self.count[1::2], self.count[0::2])
        self.newest[half:] = np.iinfo(np.int64).min
        self.count[half:] = -1
        self.width *= 2

    def finish(self):
        """The envelope's rows in bucket order: one per bucket of one row, minima then maxima per wider one."""
        if self.thin.sample:
            used = np.flatnonzero(self.count >= 0)
            return {key: col[used] for key, col in self.lo.items()}
        used = np.flatnonzero(self.count)
        two = self.count[used] > 1
        pick = np.stack([np.ones(len(used), bool), two], axis=1).ravel()
        out = {}
        for key, lo in self.lo.items():
            both = np.stack([lo[used], self.hi[key][used]], axis=1)
            out[key] = both.reshape((2 * len(used),) + lo.shape[1:])[pick]
        return out

    def kept_columns(self):
        out = {}
        for key, parts in self.kept.items():
            idx = np.concatenate([i for i, _ in parts])
            out[key] = np.concatenate([v for _, v in parts])[np.argsort(idx, kind="stable")]
        return out
