"""The configuration schema, as `hdrac-controller --print-schema` prints it (config/src/config_schema.cpp, the
one table of scenario keys): every key's type, bounds, default, names and help. Read once per process."""
import functools
import json
import subprocess

from .paths import ToolError, build_program


@functools.lru_cache(maxsize=None)
def fields():
    """{key: field} in the table's order."""
    exe = build_program("hdrac-controller")
    try:
        r = subprocess.run([exe, "--print-schema"], capture_output=True, text=True, timeout=30)
    except OSError as e:
        raise ToolError(f"cannot run {exe} --print-schema ({e.strerror}): build first (make build)")
    if r.returncode != 0:
        raise ToolError(f"{exe} --print-schema failed ({r.returncode}): {r.stderr.strip()}")
    return {f["key"]: f for f in json.loads(r.stdout)["fields"]}


def names(key):
    """The names a choice key takes, in the table's order."""
    f = fields().get(key)
    if f is None or "names" not in f:
        raise ToolError(f"the configuration schema has no choice {key}")
    return tuple(f["names"])
