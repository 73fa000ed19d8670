#!/usr/bin/env python3
"""Garbage on the bus during the main command: `tools/hdrac launch scenarios/example2.yaml --realtime` while
--senders processes (one per CPU by default, at nice 19) send seeded random datagrams to the same LCM group
and port, --rate of them a second in all (default 20 000: four times the run's own 5 000 messages a second;
0: as fast as they can).

    blast.py [--seconds S] [--seed N] [--senders K] [--rate R] [--port P]
    blast.py --send --port P --seed N [--rate R]   (one sender alone: until SIGTERM, then prints its counts)

Why a rate: every datagram on the group is copied to every socket joined to it, in the sender's system call,
and held in each receiver's buffer until read. Unpaced, the senders reached 29 000-43 000 datagrams/s on one
2-vCPU machine and 61 000/s on another, where the kernel then dropped thousands on hdrac-logger's 64 MiB
socket buffer during the host's own stalls of up to a second (docs/testing.md): the loss the launcher rightly
reports, and a judgement of the host, not of the code under test.

The datagrams, in a seeded random mix: LC02 headers with random sequence numbers and channels (printable or
not), LC02 datagrams of 8 bytes or less (which LCM 1.5.3 makes into a 4 GiB message), LC03 fragment headers
with absurd sizes, offsets and counts (some on real channels), headers cut short, the real channels with
garbage payloads, and pure noise. Asserts: the launch exits 0, with every child (logger, controller,
plant) exiting 0 and the plant ending the run; the launcher's own receiver rejected garbage (its counts,
from --summary-json); the log holds the plant's states (a timing bound: periods the machine's stalls took
are not the blast's doing) and replays bit for bit; the senders sent at least 1000 datagrams per second of
the run (as many as the machine left them: the rate is a figure, not a judgement of the host)."""
import argparse
import json
import os
import random
import re
import signal
import socket
import struct
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import faultlib as F  # noqa: E402
from hdrac_tools import busrecv, channels as CH, logread, metrics  # noqa: E402
from hdrac_tools.busrecv import FRAGMENT_HEADER, FRAGMENT_MAGIC as LC03, SHORT_MAGIC as LC02  # noqa: E402

RATE_HZ = 1000


def replay(log):
    r = subprocess.run([os.path.join(F.BUILD, "bin", "hdrac-replay"), log, "--json"], capture_output=True, text=True,
                       timeout=300)
    out = json.loads(r.stdout) if r.stdout.strip().startswith("{") else {}
    return r.returncode, out, r.stdout + r.stderr
KINDS = ("lc02_random", "lc02_short", "lc03_random", "lc03_real_channel", "truncated", "real_channel_garbage", "noise")


def datagram(rng, kind, real):
    if kind == "lc02_random":
        ch = rng.randbytes(rng.randint(1, 70)).replace(b"\0", b"") if rng.random() < 0.5 else \
            bytes(rng.choice(range(0x21, 0x7f)) for _ in range(rng.randint(1, 70)))
        return LC02 + rng.randbytes(4) + ch + (b"\0" if rng.random() < 0.8 else b"") + rng.randbytes(rng.randint(0, 600))
    if kind == "lc02_short":
        return LC02 + rng.randbytes(rng.randint(0, 4))
    if kind in ("lc03_random", "lc03_real_channel"):
        size = rng.choice((0, 1, rng.randint(1, 1 << 16), rng.randint(1, 1 << 32) - 1))
        head = FRAGMENT_HEADER.pack(LC03, rng.getrandbits(32), size, rng.choice((0, rng.getrandbits(32))),
                           rng.getrandbits(16) if rng.random() < 0.5 else 0, rng.getrandbits(16))
        ch = rng.choice(real) + b"\0" if kind == "lc03_real_channel" else b""
        return head + ch + rng.randbytes(rng.randint(0, 1400))
    if kind == "truncated":
        return rng.choice((LC02, LC03)) + rng.randbytes(rng.randint(0, 15))
    if kind == "real_channel_garbage":
        return LC02 + rng.randbytes(4) + rng.choice(real) + b"\0" + rng.randbytes(rng.randint(0, 700))
    return rng.randbytes(rng.randint(1, 1400))


def send(port, seed, rate=0.0):
    """Sends until SIGTERM, `rate` datagrams a second (0: as fast as the socket takes them); prints
    {"sent": N, "seconds": S, "kinds": {...}}."""
    os.nice(19)
    stop = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    m = re.match(r"udpm://([0-9.]+):(\d+)", F.url(port))
    dest = (m.group(1), int(m.group(2)))
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, 0)
    rng = random.Random(seed)
    real = [c.encode() for c in (CH.STATE, CH.COMMAND, CH.STATUS, CH.TARGET, CH.CONFIG, CH.TIMING)]
    # a pool of datagrams made in advance, so the send loop runs at the socket's speed, not the generator's
    pool = [(k, datagram(rng, k, real)) for k in (rng.choice(KINDS) for _ in range(20000))]
    counts = dict.fromkeys(KINDS, 0)
    sent, errors, t0 = 0, 0, time.monotonic()
    print("sending", flush=True)
    while not stop:
        for k, d in pool[rng.randrange(len(pool)):]:
            if stop:
                break
            try:
                s.sendto(d, dest)
            except OSError:  # ENOBUFS under the load it makes
                errors += 1
                continue
            sent += 1
            counts[k] += 1
            if rate > 0 and sent % 64 == 0:
                ahead = t0 + sent / rate - time.monotonic()
                if ahead > 0:
                    time.sleep(ahead)
    print(json.dumps({"sent": sent, "send_errors": errors, "seconds": time.monotonic() - t0, "kinds": counts}), flush=True)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--seed", type=int, default=20261224)
    ap.add_argument("--port", type=int, default=F.PORT)
    ap.add_argument("--senders", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--rate", type=float, default=20000.0, help="datagrams a second, all senders together")
    ap.add_argument("--send", action="store_true")
    a = ap.parse_args()
    if a.send:
        send(a.port, a.seed, a.rate)
        return
    T = F.Failures("blast")
    wd = F.workdir("blast")
    log, summary = os.path.join(wd, "run.lcmlog"), os.path.join(wd, "launch.json")
    for p in (log, summary):
        if os.path.exists(p):
            os.unlink(p)
    senders = [subprocess.Popen([sys.executable, os.path.abspath(__file__), "--send", "--port", str(a.port),
                                 "--seed", str(a.seed + k), "--rate", repr(a.rate / a.senders)],
                                stdout=subprocess.PIPE, text=True)
               for k in range(a.senders)]
    T.check(all(p.stdout.readline().strip() == "sending" for p in senders), f"the {a.senders} sender(s) started")
    t0 = time.monotonic()
    r = subprocess.run([os.path.join(F.SOURCE, "tools", "hdrac"), "launch", os.path.join(F.SOURCE, "scenarios", "example2.yaml"),
                        "--realtime", "--rate", str(RATE_HZ), "--duration", f"{a.seconds:g}", "--lcm-url", F.url(a.port),
                        "--log", log, "--summary-json", summary, "-q"],
                       capture_output=True, text=True, timeout=a.seconds + 120)
    run = (t0, time.monotonic())
    sent = {"sent": 0, "seconds": 0.0}
    for p in senders:
        p.send_signal(signal.SIGTERM)
    for p in senders:
        out, _ = p.communicate(timeout=30)
        one = json.loads(out.strip().splitlines()[-1])
        print(f"sender: {one}")
        sent["sent"] += one["sent"]
        sent["seconds"] = max(sent["seconds"], one["seconds"])
    print(r.stdout + r.stderr)
    T.figure("datagrams_sent", sent["sent"])
    T.figure("datagrams_per_s", round(sent["sent"] / max(sent["seconds"], 1e-9)))
    # what the machine leaves nice-19 senders: 29 000-43 000 datagrams/s alone here, 1 600/s beside two busy
    # loops at normal priority; the check is that the blast ran throughout, not how fast the host is
    rate = sent["sent"] / max(a.seconds, 1e-9)
    T.check(rate >= 1000, f"the senders sent at least 1000 datagrams per second of the run: {rate:.0f}/s")
    T.check(r.returncode == 0, f"tools/hdrac launch --realtime exits 0 under the blast (exit {r.returncode})")
    T.check(os.path.exists(summary), "the launcher wrote its summary")
    if os.path.exists(summary):
        with open(summary) as f:
            sm = json.load(f)
        exits = {name: c["exit"] for name, c in sm["children"].items()}
        T.check(all(v == 0 for v in exits.values()) and len(exits) == 3,
                f"every child exits 0: {exits}")
        T.check(sm["failure"] is None, f"the launcher reports no failure ({sm['failure']})")
        bus = sm.get("bus") or {}
        T.figure("launcher_bus", bus)
        T.check(bus.get("rejected", 0) > 1000, f"the launcher's receiver rejected the garbage it heard: {bus.get('rejected')}")
    m = metrics.compute(logread.read_log(log, None)) if os.path.exists(log) else None
    T.check(m is not None, "the log exists")
    if m is not None:
        periods = a.seconds * RATE_HZ
        # the plant's states: what decodes as joint_state_t on the channel (garbage on it does not)
        genuine = [e for e in F.read_log(log) if e.channel == CH.STATE and e.msg is not None]
        states = len(genuine)
        T.figure("garbage_logged_on_state_channel", m["messages"].get(CH.STATE, 0) - states)
        period_ms = 1e3 / RATE_HZ
        T.figure("states", states)
        T.figure("controller_overruns", m["overruns"])
        T.check(states <= periods + 1, f"the plant ended the run: at most {periods + 1:.0f} states: {states}")
        T.check(states >= 0.95 * periods, f"the log holds at least 95 % of the {periods:.0f} periods' states: {states}",
                bound=F.bound(0.05 * periods * period_ms, (periods - states) * period_ms, run))
        rc, rep, text = replay(log)
        T.check(rc == 0, f"the log replays bit for bit ({text.strip()[:200]})")
        compared = rep.get("compared", 0)
        T.check(compared > 0.85 * periods, f"the replay compared more than 85 % of the periods: {compared}",
                bound=F.bound(0.15 * periods * period_ms, (periods - compared) * period_ms, run))
    T.finish()


if __name__ == "__main__":
    main()
