"""tools/hdrac export: an LCM log as MCAP (JSON messages, a JSON Schema per hdrac type), for Foxglove.

Every event of the log becomes one MCAP message on a topic named as its LCM channel, with the logger's
timestamp as log and publish time. A message of an hdrac type (found by the channel, else by its
fingerprint) is its decoded fields as JSON, in the type's field order; non-finite floats become null (JSON
has no NaN). An event no hdrac type decodes goes on the same topic under the schema lcm.raw: its
fingerprint and payload in base64.
"""
import argparse
import base64
import json
import math
import os
import re
import struct
import sys

import numpy as np
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.well_known import MessageEncoding, SchemaEncoding

from . import jsonrows, logread
from .paths import REPO_ROOT, ToolError, import_types

RAW_SCHEMA = "lcm.raw"
LCMTYPES_DIR = os.path.join(REPO_ROOT, "lcmtypes")

_JSON_TYPES = {"int8_t": "integer", "int16_t": "integer", "int32_t": "integer", "int64_t": "integer",
               "byte": "integer", "boolean": "boolean", "string": "string", "float": "number", "double": "number"}


def field_comments(type_name):
    """Field name -> its comment in lcmtypes/<type>.lcm (units live there), continuation lines joined."""
    path = os.path.join(LCMTYPES_DIR, type_name + ".lcm")
    out, last = {}, None
    try:
        with open(path, encoding="utf-8") as f:
            lines = f.read().splitlines()
    except OSError:
        return out
    decl = re.compile(r"^\s*(?!const\b)[A-Za-z_][\w.]*\s+([A-Za-z_]\w*)\s*(\[[^\]]*\])*\s*;\s*(//\s*(.*))?$")
    for line in lines:
        m = decl.match(line)
        if m:
            last = m.group(1)
            out[last] = (m.group(4) or "").strip()
        elif last and re.match(r"^\s*//", line) and out.get(last):
            out[last] += " " + line.strip()[2:].strip()
        else:
            last = None
    return out


def json_schema(cls, full_name):
    comments = field_comments(full_name.split(".")[-1])
    props = {}
    for field, typename, dims in zip(cls.__slots__, cls.__typenames__, cls.__dimensions__):
        if typename not in _JSON_TYPES:
            raise ToolError(f"{full_name}.{field}: nested type {typename} is not supported by the export")
        item = {"type": ["number", "null"] if _JSON_TYPES[typename] == "number" else _JSON_TYPES[typename]}
        for dim in reversed(dims or []):
            item = {"type": "array", "items": item}
            if isinstance(dim, int):
                item["minItems"] = item["maxItems"] = dim
        if comments.get(field):
            item["description"] = comments[field]
        props[field] = item
    doc = (cls.__doc__ or "").strip()
    schema = {"$schema": "http://json-schema.org/draft-07/schema#", "title": full_name, "type": "object",
              "properties": props, "required": list(cls.__slots__)}
    if doc:
        schema["description"] = doc
    return schema


def _jsonable(v):
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    if isinstance(v, bytes):
        return list(v)
    return v


def message_json(msg):
    return {f: _jsonable(getattr(msg, f)) for f in msg.__slots__}


def hdrac_classes():
    types = import_types()
    return {name: getattr(types, name) for name in sorted(set(logread.CHANNEL_TYPES.values()))
            if getattr(types, name, None) is not None}


RAW_JSON_SCHEMA = {"$schema": "http://json-schema.org/draft-07/schema#", "title": RAW_SCHEMA, "type": "object",
                   "description": "an LCM payload that no hdrac type decodes",
                   "properties": {"fingerprint": {"type": "string", "description": "first 8 bytes, hex"},
                                  "payload_base64": {"type": "string"}}}

# Events read before their records are made: each payload length of each channel is rendered at once.
WINDOW = 16384
# A chunk's records (uncompressed), as the mcap writer's default chunk size.
CHUNK_BYTES = 1 << 20


def _candidates(channel, data, classes, by_fingerprint):
    split = logread.split_channel(channel)
    out = []
    if split is not None and logread.CHANNEL_TYPES[split[1]] in classes:
        name = logread.CHANNEL_TYPES[split[1]]
        out.append((name, classes[name]))
    if data[:8] in by_fingerprint:
        out.append(by_fingerprint[data[:8]])
    return out


def message_body(channel, data, classes, by_fingerprint):
    """(schema name, class or None for lcm.raw, JSON text) of one event: the first candidate type that decodes
    it (the channel's, then the fingerprint's), else the raw payload."""
    for name, cls in _candidates(channel, data, classes, by_fingerprint):
        try:
            body = message_json(cls.decode(data))
        except Exception:   # a payload the type cannot decode: raw below (never fatal)
            continue
        return "hdrac." + name, cls, json.dumps(body, allow_nan=False, separators=(",", ":")).encode()
    body = {"fingerprint": data[:8].hex(), "payload_base64": base64.b64encode(data).decode()}
    return RAW_SCHEMA, None, json.dumps(body, allow_nan=False, separators=(",", ":")).encode()


class _Channels:
    """The MCAP's schemas and channels, registered at their first message: (topic, schema name) -> id."""

    def __init__(self, writer):
        self.w, self.schemas, self.ids = writer, {}, {}

    def id(self, topic, schema_name, cls):
        key = (topic, schema_name)
        if key not in self.ids:
            if schema_name not in self.schemas:
                schema = json_schema(cls, schema_name) if cls is not None else RAW_JSON_SCHEMA
                self.schemas[schema_name] = self.w.register_schema(
                    name=schema_name, encoding=SchemaEncoding.JSONSchema, data=json.dumps(schema, indent=1).encode())
            self.ids[key] = self.w.register_channel(topic=topic, message_encoding=MessageEncoding.JSON,
                                                    schema_id=self.schemas[schema_name])
        return self.ids[key]


class _Index:
    """A MessageIndex record made whole beforehand (the writer writes it after its chunk)."""

    def __init__(self, record):
        self.record = record

    def write(self, stream):
        stream.write(self.record)


class _BulkChunk:
    """Stands in for the mcap writer's chunk builder: takes a window's records at once (the writer's own
    builder makes a Python object per message). The writer still writes the chunks, indexes and summary."""

    def __init__(self, statistics):
        self.stats = statistics
        self.parts, self.count, self.num_messages = [], 0, 0
        self.message_indices = {}
        self.message_start_time = self.message_end_time = 0

    def _record(self, record):
        rb = RecordBuilder()
        record.write(rb)
        data = rb.end()
        self.parts.append(data)
        self.count += len(data)

    add_schema = add_channel = _record

    def add_records(self, records, sizes, channel_ids, times):
        """records: the Message records of a run of messages in order; sizes, channel_ids, times (ns) per
        message."""
        offsets = self.count + np.concatenate(([0], np.cumsum(sizes[:-1])))
        for cid in dict.fromkeys(channel_ids.tolist()):
            mine = channel_ids == cid
            pairs = np.empty((int(mine.sum()), 2), "<u8")
            pairs[:, 0], pairs[:, 1] = times[mine], offsets[mine]
            head = struct.pack("<BQHI", Opcode.MESSAGE_INDEX, 6 + pairs.nbytes, cid, pairs.nbytes)
            old = self.message_indices.get(cid)
            self.message_indices[cid] = _Index(head + pairs.tobytes() if old is None else
                                               _grow_index(old.record, pairs))
            self.stats.channel_message_counts[cid] += len(pairs)
        lo, hi = int(times.min()), int(times.max())
        if self.stats.message_count == 0:
            self.stats.message_start_time = lo
        self.stats.message_start_time = min(self.stats.message_start_time, lo)
        self.stats.message_end_time = max(self.stats.message_end_time, hi)
        self.stats.message_count += len(sizes)
        if self.num_messages == 0:
            self.message_start_time = lo
        self.message_start_time = min(self.message_start_time, lo)
        self.message_end_time = max(self.message_end_time, hi)
        self.num_messages += len(sizes)
        self.parts.append(records)
        self.count += len(records)

    def end(self):
        data = b"".join(self.parts)
        self.parts = []
        return data

    def reset(self):
        self.parts, self.count, self.num_messages = [], 0, 0
        self.message_indices = {}
        self.message_start_time = self.message_end_time = 0


def _grow_index(record, pairs):
    """A MessageIndex record with pairs appended (its two lengths moved on)."""
    cid, n = struct.unpack_from("<HI", record, 9)
    n += pairs.nbytes
    return struct.pack("<BQHI", Opcode.MESSAGE_INDEX, 6 + n, cid, n) + record[15:] + pairs.tobytes()


class _Window:
    """Events in log order, turned into Message records a window at a time: a channel's payloads of one
    fingerprint and length that one layout describes (logread._layout) go to libhdrac_jsonrows at once, every
    other event through message_body."""

    def __init__(self, writer, classes, by_fingerprint):
        self.w, self.classes, self.by_fingerprint = writer, classes, by_fingerprint
        self.channels = _Channels(writer)
        # the writer's private chunk builder and statistics, as mcap 1.6.0 (tools/requirements.txt) names them
        self.builder = _BulkChunk(writer._Writer__statistics)
        writer._Writer__chunk_builder = self.builder
        self.programs = {}   # (class, length) -> jsonrows.Program
        self.counts = {}     # topic -> messages so far (the sequence)
        self.raw = {}        # topic -> messages kept as lcm.raw
        self.events = []

    def _program(self, cls, length, payloads):
        key = (cls, length)
        if key not in self.programs:
            for d in payloads:  # the layout of the first payload of this length that decodes
                try:
                    m = cls.decode(d)
                except Exception:
                    continue
                lay = logread._layout(cls, m)
                if lay is not None and lay.itemsize == length:
                    self.programs[key] = jsonrows.Program(cls, lay)
                break
        return self.programs.get(key)

    def flush(self):
        evs, self.events = self.events, []
        n = len(evs)
        if not n:
            return
        groups, seq = {}, [0] * n
        counts = self.counts
        for i, (topic, _, data) in enumerate(evs):
            c = counts[topic] = counts.get(topic, 0) + 1
            seq[i] = c
            groups.setdefault((topic, len(data), data[:8]), []).append(i)
        seq = (np.array(seq, np.int64) & 0xFFFFFFFF).astype(np.uint32)
        t_ns = np.fromiter((t for _, t, _ in evs), np.int64, n).astype(np.uint64) * np.uint64(1000)
        parts, cids = [None] * n, np.zeros(n, np.int64)
        rendered, single = [], []   # (topic, (name, cls), Program, event indices, rows); indices for message_body
        for (topic, length, fp), idx in groups.items():
            found = self.by_fingerprint.get(fp)
            prog = self._program(found[1], length, (evs[i][2] for i in idx)) if found else None
            if prog is None:
                single += idx
                continue
            idx = np.asarray(idx)
            rows = np.frombuffer(b"".join([evs[i][2] for i in idx]), dtype=prog.dtype)
            ok = prog.fits(rows)
            if not ok.all():
                single += idx[~ok].tolist()
                idx, rows = idx[ok], rows[ok]
            if len(idx):
                rendered.append((topic, found, prog, idx, rows))
        bodies = {i: message_body(evs[i][0], evs[i][2], self.classes, self.by_fingerprint) for i in sorted(single)}
        # channels registered in the order of their first message, as a message at a time would
        first = [(int(idx[0]), topic, "hdrac." + found[0], found[1]) for topic, found, _, idx, _ in rendered]
        first += [(i, evs[i][0], name, cls) for i, (name, cls, _) in bodies.items()]
        for _, topic, name, cls in sorted(first, key=lambda f: f[0]):
            self.channels.id(topic, name, cls)
        for topic, found, prog, idx, rows in rendered:
            cid = self.channels.id(topic, "hdrac." + found[0], found[1])
            buf, ends, left = prog.records(rows, cid, seq[idx], t_ns[idx])
            view = memoryview(buf)
            starts = np.concatenate(([0], ends[:-1]))
            for i, a, b in zip(idx.tolist(), starts.tolist(), ends.tolist()):
                parts[i] = view[a:b]
            cids[idx] = cid
            for i in idx[left].tolist():   # a string beyond ASCII: Python decodes and escapes it
                bodies[i] = message_body(evs[i][0], evs[i][2], self.classes, self.by_fingerprint)
        for i, (name, cls, body) in bodies.items():
            if name == RAW_SCHEMA:
                self.raw[evs[i][0]] = self.raw.get(evs[i][0], 0) + 1
            cid = cids[i] = self.channels.id(evs[i][0], name, cls)
            parts[i] = struct.pack("<BQHIQQ", Opcode.MESSAGE, 22 + len(body), cid, int(seq[i]), int(t_ns[i]),
                                   int(t_ns[i])) + body
        sizes = np.fromiter(map(len, parts), np.int64, n)
        # chunks of about CHUNK_BYTES, as the writer's own would be
        cut = np.searchsorted(np.cumsum(sizes), np.arange(1, int(sizes.sum()) // CHUNK_BYTES + 1) * CHUNK_BYTES)
        bounds = [0] + [int(c) + 1 for c in cut if 0 <= c < n - 1] + [n]
        for a, b in zip(bounds[:-1], bounds[1:]):
            if a >= b:
                continue
            self.builder.add_records(b"".join(parts[a:b]), sizes[a:b], cids[a:b], t_ns[a:b])
            self.w.flush()


def _export_by_message(log_path, w, classes, by_fingerprint, tail):
    """Each event decoded and written on its own (no libhdrac_jsonrows): the reference the windows match."""
    channels, counts, raw = _Channels(w), {}, {}
    for ev in logread.events(log_path, tail=tail):
        name, cls, body = message_body(ev.channel, ev.data, classes, by_fingerprint)
        if name == RAW_SCHEMA:
            raw[ev.channel] = raw.get(ev.channel, 0) + 1
        cid = channels.id(ev.channel, name, cls)
        counts[ev.channel] = counts.get(ev.channel, 0) + 1
        t_ns = int(ev.timestamp) * 1000
        w.add_message(channel_id=cid, log_time=t_ns, publish_time=t_ns, sequence=counts[ev.channel], data=body)
    return counts, raw


def export(log_path, out_path, by_message=None):
    """{"messages": {channel: count}, "raw": {channel: events kept as lcm.raw}, "truncated_bytes": those of a
    last event cut short}. by_message: True renders each message in Python (the reference), False needs
    libhdrac_jsonrows, None uses it when built."""
    from mcap.writer import Writer

    classes = hdrac_classes()
    by_fingerprint = {cls._get_packed_fingerprint(): (name, cls) for name, cls in classes.items()}
    if by_message is None:
        by_message = not jsonrows.available()
    elif not by_message and not jsonrows.available():
        raise ToolError("libhdrac_jsonrows is not built (ninja -C build hdrac_jsonrows)")
    tmp = out_path + ".tmp"
    os.makedirs(os.path.dirname(os.path.abspath(out_path)), exist_ok=True)
    try:
        with open(tmp, "wb") as f:
            w = Writer(f)
            w.start(profile="", library="hdrac export")
            tail = {}
            if by_message:
                counts, raw = _export_by_message(log_path, w, classes, by_fingerprint, tail)
            else:
                win = _Window(w, classes, by_fingerprint)
                pending = win.events
                for _, timestamp, channel, data in logread.event_tuples(log_path, tail=tail):
                    pending.append((channel, timestamp, data))
                    if len(pending) >= WINDOW:
                        win.flush()
                        pending = win.events
                win.flush()
                counts, raw = win.counts, win.raw
            if not counts:
                raise ToolError(f"{log_path}: the log holds no events")
            w.add_metadata("hdrac", {"source_log": os.path.basename(log_path)})
            w.finish()
        os.replace(tmp, out_path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return {"messages": counts, "raw": raw, "truncated_bytes": tail.get("truncated_bytes", 0)}


def main(argv):
    p = argparse.ArgumentParser(
        prog="hdrac export",
        description="An LCM log as MCAP for Foxglove: every message on a topic named as its channel, as JSON "
                    "with a JSON Schema per hdrac type, at the log's timestamps (non-finite floats as null).")
    p.add_argument("log", metavar="LOG")
    p.add_argument("-o", "--output", metavar="FILE.mcap", help="default: <LOG without extension>.mcap")
    a = p.parse_args(argv)
    out = a.output or os.path.splitext(a.log)[0] + ".mcap"
    if not jsonrows.available():
        print("hdrac export: libhdrac_jsonrows is not built (ninja -C build hdrac_jsonrows): every message is "
              "rendered in Python, the same MCAP, several times slower", file=sys.stderr)
    done = export(a.log, out)
    line = logread.unreadable_summary(os.path.basename(a.log), done["raw"],
                                      logread.foreign_channels(done["messages"]), done["truncated_bytes"],
                                      "payloads no hdrac type decodes, kept as lcm.raw")
    if line:
        print(f"hdrac export: {line}", file=sys.stderr)
    print(out)
    return 0
