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

from . import logread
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
        lines = open(path, encoding="utf-8").read().splitlines()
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


def export(log_path, out_path):
    from mcap.well_known import MessageEncoding, SchemaEncoding
    from mcap.writer import Writer

    classes = hdrac_classes()
    by_fingerprint = {cls._get_packed_fingerprint(): (name, cls) for name, cls in classes.items()}
    schema_ids, channel_ids, counts = {}, {}, {}
    tmp = out_path + ".tmp"
    os.makedirs(os.path.dirname(os.path.abspath(out_path)), exist_ok=True)
    try:
        with open(tmp, "wb") as f:
            w = Writer(f)
            w.start(profile="", library="hdrac export")

            def channel(topic, schema_name, schema):
                key = (topic, schema_name)
                if key not in channel_ids:
                    if schema_name not in schema_ids:
                        schema_ids[schema_name] = w.register_schema(
                            name=schema_name, encoding=SchemaEncoding.JSONSchema,
                            data=json.dumps(schema, indent=1).encode())
                    channel_ids[key] = w.register_channel(topic=topic, message_encoding=MessageEncoding.JSON,
                                                          schema_id=schema_ids[schema_name])
                return channel_ids[key]

            for ev in logread.events(log_path):
                split = logread.split_channel(ev.channel)
                candidates = []
                if split is not None and logread.CHANNEL_TYPES[split[1]] in classes:
                    name = logread.CHANNEL_TYPES[split[1]]
                    candidates.append((name, classes[name]))
                if ev.data[:8] in by_fingerprint:
                    candidates.append(by_fingerprint[ev.data[:8]])
                body = schema_name = schema = None
                for name, cls in candidates:
                    try:
                        body = message_json(cls.decode(ev.data))
                    except Exception:   # a payload the type cannot decode: raw below (never fatal)
                        continue
                    schema_name, schema = "hdrac." + name, None
                    if schema_name not in schema_ids:
                        schema = json_schema(cls, schema_name)
                    break
                if body is None:
                    schema_name = RAW_SCHEMA
                    schema = {"$schema": "http://json-schema.org/draft-07/schema#", "title": RAW_SCHEMA,
                              "type": "object", "description": "an LCM payload that no hdrac type decodes",
                              "properties": {"fingerprint": {"type": "string", "description": "first 8 bytes, hex"},
                                             "payload_base64": {"type": "string"}}}
                    body = {"fingerprint": ev.data[:8].hex(), "payload_base64": base64.b64encode(ev.data).decode()}
                cid = channel(ev.channel, schema_name, schema)
                counts[ev.channel] = counts.get(ev.channel, 0) + 1
                t_ns = int(ev.timestamp) * 1000
                w.add_message(channel_id=cid, log_time=t_ns, publish_time=t_ns, sequence=counts[ev.channel],
                              data=json.dumps(body, allow_nan=False, separators=(",", ":")).encode())
            if not counts:
                raise ToolError(f"{log_path}: the log holds no events")
            w.add_metadata("hdrac", {"source_log": os.path.basename(log_path)})
            w.finish()
        os.replace(tmp, out_path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return counts


def main(argv):
    p = argparse.ArgumentParser(
        prog="hdrac export",
        description="An LCM log as MCAP for Foxglove: every message on a topic named as its channel, as JSON "
                    "with a JSON Schema per hdrac type, at the log's timestamps (non-finite floats as null).")
    p.add_argument("log", metavar="LOG")
    p.add_argument("-o", "--output", metavar="FILE.mcap", help="default: <LOG without extension>.mcap")
    a = p.parse_args(argv)
    out = a.output or os.path.splitext(a.log)[0] + ".mcap"
    export(a.log, out)
    print(out)
    return 0
