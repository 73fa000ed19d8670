"""Example 2 with HDRAC in lockstep through both daemons on each transport: --transport udpm (hdrac's own
sockets) and --transport lcm (stock LCM) with hdrac-logger, and udpm recorded by LCM's own lcm-logger. Each
log replays bit for bit, and the three carry the same messages, byte for byte, on every deterministic
channel: the wire does not reach the law. lcm-logger may lose messages (it counts nothing; that is why
hdrac-logger exists): what it logged must be the same messages in the same order, and what it lost exactly
what the launcher reports it lost."""
import os
import re
import subprocess

from e2e import HDRAC, ROOT, URL, check, deterministic, finish, launch, replay, workdir
from hdrac_tools import channels as CH

d = workdir("transports")
runs = {
    "udpm": ("--transport", "udpm"),
    "lcm": ("--transport", "lcm"),
    "udpm, lcm-logger": ("--transport", "udpm", "--logger", "lcm-logger"),
}
logs = {}
lcm_logger_lost = {}  # channel -> messages the launcher says lcm-logger lost
for name, flags in runs.items():
    logs[name] = f"{d}/example2-{name.replace(', ', '-')}.lcmlog"
    if "lcm-logger" not in flags:
        check(launch("example2.yaml", logs[name], "--scheme", "hdrac", *flags) == 0, f"{name}: launch exits 0")
        continue
    r = subprocess.run([HDRAC, "launch", os.path.join(ROOT, "scenarios", "example2.yaml"), "--log", logs[name],
                        "--lcm-url", URL, "-q", "--scheme", "hdrac", *flags], capture_output=True, text=True,
                       timeout=300)
    lost = re.search(r"the log lacks \d+ of the \d+ genuine messages the launcher received \(([^)]*)\): lcm-logger "
                     r"lost them", r.stderr)
    if lost:
        lcm_logger_lost = {ch: int(n) for ch, n in re.findall(r"(\w+) (\d+)", lost.group(1))}
    check(r.returncode == 0 or (r.returncode == 1 and lost and r.stderr.count("failed:") == 1),
          f"{name}: launch exits 0, or 1 only for what lcm-logger lost ({r.returncode}: {r.stderr.strip()[-300:]})")
    print(f"figure lcm_logger_lost = {sum(lcm_logger_lost.values())} messages {lcm_logger_lost}")



for name, log in logs.items():
    rc, out, text = replay(log)
    check(rc == 0 and out.get("bit_identical") and out.get("compared", 0) > 900,
          f"{name}: replay recomputes {out.get('compared')} commands bit for bit ({text.strip()[:200]})")

ref = deterministic(logs["udpm"])
check(len(ref.get((CH.STATE,), [])) == 1334, f"udpm: a state every 3 ms up to 4 s ({len(ref.get((CH.STATE,), []))} of 1334)")


def in_order(part, whole):
    """part is whole with some messages left out, the rest in the same order."""
    it = iter(whole)
    return all(any(x == y for y in it) for x in part)


for name in ("lcm", "udpm, lcm-logger"):
    other = deterministic(logs[name])
    check(sorted(other) == sorted(ref), f"{name}: the same channels as udpm ({sorted(other)})")
    for key in sorted(ref):
        a, b = ref[key], other.get(key, [])
        if name == "lcm":
            check(len(a) > 0 and a == b, f"{name}: {'/'.join(key)} byte-identical to udpm's ({len(b)} and {len(a)} messages)")
            continue
        check(len(a) > 0 and in_order(b, a), f"{name}: {'/'.join(key)} udpm's messages in order, byte for byte "
                                              f"({len(b)} of {len(a)})")
    if name == "lcm":
        continue
    for ch in sorted({key[0] for key in ref}):
        gone = sum(len(ref[k]) - len(other.get(k, [])) for k in ref if k[0] == ch)
        check(gone == lcm_logger_lost.get(ch, 0), f"{name}: {ch}: the {gone} messages missing are those the launcher "
                                                  f"reports lcm-logger lost ({lcm_logger_lost.get(ch, 0)})")
finish()
