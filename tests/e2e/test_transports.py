"""Example 2 with HDRAC in lockstep through both daemons on each transport: --transport udpm (hdrac's own
sockets) and --transport lcm (stock LCM) with hdrac-logger, and udpm recorded by LCM's own lcm-logger. Each
log replays bit for bit, and the three carry the same messages, byte for byte, on every deterministic
channel: the wire does not reach the law."""
from e2e import check, deterministic, finish, launch, replay, workdir
from hdrac_tools import channels as CH

d = workdir("transports")
runs = {
    "udpm": ("--transport", "udpm"),
    "lcm": ("--transport", "lcm"),
    "udpm, lcm-logger": ("--transport", "udpm", "--logger", "lcm-logger"),
}
logs = {}
for name, flags in runs.items():
    logs[name] = f"{d}/example2-{name.replace(', ', '-')}.lcmlog"
    check(launch("example2.yaml", logs[name], "--scheme", "hdrac", *flags) == 0, f"{name}: launch exits 0")



for name, log in logs.items():
    rc, out, text = replay(log)
    check(rc == 0 and out.get("bit_identical") and out.get("compared", 0) > 900,
          f"{name}: replay recomputes {out.get('compared')} commands bit for bit ({text.strip()[:200]})")

ref = deterministic(logs["udpm"])
check(len(ref.get((CH.STATE,), [])) == 1334, f"udpm: a state every 3 ms up to 4 s ({len(ref.get((CH.STATE,), []))} of 1334)")
for name in ("lcm", "udpm, lcm-logger"):
    other = deterministic(logs[name])
    check(sorted(other) == sorted(ref), f"{name}: the same channels as udpm ({sorted(other)})")
    for key in sorted(ref):
        a, b = ref[key], other.get(key, [])
        check(len(a) > 0 and a == b, f"{name}: {'/'.join(key)} byte-identical to udpm's ({len(b)} and {len(a)} messages)")
finish()
