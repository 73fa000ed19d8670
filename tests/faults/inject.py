#!/usr/bin/env python3
"""hdrac fault injector: hostile messages on the hdrac channels, counted per channel and class.

    inject.py --lcm-url URL [--channel-prefix P] [--channels STATE,TARGET,...] [--count N] [--rate HZ]
              [--seed S] [--manifest FILE] [--wait-states K] [--raw-udp N]

Sends --count messages of every class that applies to a channel, interleaved in a seeded random order at
--rate messages per second (paced, so that no daemon queue overflows: every message must reach a
counter). Classes:

  every channel  random       random bytes (1..600 B) that are no valid encoding
                 truncated    a valid encoding of the channel's type cut short
                 fingerprint  a valid encoding under another type's fingerprint
  STATE, COMMAND num_joints   a well-formed message with num_joints in {0, 1, 5, 7, 12} (arrays to match)
                 huge         num_joints 2^31-1, 10^6 or -1 over a short payload (2/3), or 200 joints in
                              full (4.8 KB state, 1.6 KB command: beyond the daemons' queue entries) (1/3)
                 nan, inf     one value (position, velocity, applied torque / torque) NaN or +-Inf
                 big          one value +-1e308
                 dup          a copy of the newest genuine message with the same seq (state_seq), a
                              changed byte elsewhere (utime + a serial number)
                 ooo          seq (state_seq) 40..200 below the newest genuine one (never 0)
                 future       the next seq (state) or the newest state_seq (command), utime 10^12 us
                              (11.6 days) ahead
  TARGET         nan, inf     a NaN or Inf coordinate of position or orientation
                 big          a coordinate of 1e308
                 quaternion   a non-unit quaternion (norm 0 or 0.5..2, never within 1e-3 of 1)
  --raw-udp N    N datagrams that are not LCM packets (random bytes, or LCM's "LC02" short-message magic
                 over random bytes) sent to the LCM group and port: LCM discards them before any daemon
                 sees them, but for an "LC02" datagram of 8 bytes or less LCM 1.5.3 may take a stale channel
                 name from its buffer and deliver a message of negative size (counted: raw_lc02_short);
                 they must not crash anything. --raw-kind lc03 sends LCM fragment headers over
                 random bytes instead (see docs/reliability.md: LCM itself then loses genuine messages).

Values of the genuine messages (seq, utime, positions) are learnt by listening to HDRAC_STATE and
HDRAC_COMMAND: the injector waits for --wait-states genuine states first. It ignores its own packets.
The manifest (JSON) holds the counts per channel and class, and the SHA-1 of every payload sent, per
channel, so a test can find each one in the lcm-logger log.
"""
import argparse
import hashlib
import json
import math
import os
import random
import re
import select
import socket
import struct
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(HERE)), "tools"))
from hdrac_tools import busrecv, channels as CH  # noqa: E402

COMMON = ["random", "truncated", "fingerprint"]
JOINT = ["num_joints", "huge", "nan", "inf", "big", "dup", "ooo", "future"]
CLASSES = {
    "STATE": COMMON + JOINT,
    "COMMAND": COMMON + JOINT,
    "TARGET": COMMON + ["nan", "inf", "big", "quaternion"],
    "STATUS": COMMON,
    "CONFIG": COMMON,
}
FUTURE_US = 10**12
# Raw datagrams: the two LCM magics (short message "LC02", fragment "LC03") over random bytes, or none.
# "lc03" garbage is kept apart: LCM 1.5.3 sizes a reassembly buffer from the claimed message size of
# every fragment header, and 500 such datagrams cost the real-time controller ~60 % of its input.
LC02, LC03 = busrecv.SHORT_MAGIC, busrecv.FRAGMENT_MAGIC  # from libhdrac_udpm_c
RAW_MAGIC = {"safe": [b"", LC02, b"\x00" * 4], "lc02": [LC02], "lc03": [LC03], "other": [b"", b"\x00" * 4],
             "all": [b"", LC02, LC03, b"\x00" * 4]}


def import_types(build):
    sys.path.insert(0, os.path.join(build, "lcmtypes"))
    import hdrac  # noqa: F401
    from hdrac import (cartesian_target_t, config_t, controller_status_t, joint_state_t, joint_torque_t)
    return {"STATE": joint_state_t, "COMMAND": joint_torque_t, "TARGET": cartesian_target_t,
            "STATUS": controller_status_t, "CONFIG": config_t}


def enc_joint(kind, fp, utime, seq, n, arrays, flags):
    """A joint_state_t / joint_torque_t encoding by hand (any num_joints, any fingerprint)."""
    b = struct.pack(">qqqi", fp, utime, seq, n)
    for a in arrays:
        b += struct.pack(">%dd" % len(a), *a)
    return b + struct.pack(">i", flags)


class Injector:
    def __init__(self, args, types):
        self.a = args
        self.t = types
        self.rng = random.Random(args.seed)
        import lcm
        self.lc = lcm.LCM(args.lcm_url)
        self.p = args.channel_prefix
        self.sent_bytes = set()
        self.state = None     # newest genuine joint_state_t
        self.command = None   # newest genuine joint_torque_t
        self.genuine_states = 0
        # Genuine values are learnt from a socket of its own (hdrac_tools.busrecv), not through an LCM
        # subscription: the raw datagrams this injector sends reach its own sockets too, and LCM 1.5.3 makes
        # an "LC02" datagram of 8 bytes or less into a message of about 4 GiB on a stale channel, which
        # crashed the injector's Python (SIGSEGV) when that channel was one it subscribed to.
        self.listen = {self.p + CH.STATE: self.on_state, self.p + CH.COMMAND: self.on_command}
        self.rx = busrecv.BusReceiver(args.lcm_url, accept=set(self.listen), rcvbuf=4 << 20)
        self.fp = {k: struct.unpack(">q", v._get_packed_fingerprint())[0] for k, v in types.items()}
        self.counts = {}
        self.digests = {}
        self.raw_udp = 0
        self.raw_lc02_short = 0  # "LC02" datagrams of 8 bytes or less: LCM 1.5.3 may make a message of them
        self.serial = 0
        self.classes = {}  # channel -> class of each payload, in the order of digests

    def on_state(self, _ch, data):
        if data in self.sent_bytes:
            return
        try:
            m = self.t["STATE"].decode(data)
        except Exception:
            return
        if m.num_joints == 6 and (self.state is None or m.seq >= self.state.seq or m.seq == 0):
            self.state = m
            self.genuine_states += 1

    def on_command(self, _ch, data):
        if data in self.sent_bytes:
            return
        try:
            m = self.t["COMMAND"].decode(data)
        except Exception:
            return
        if m.num_joints == 6:
            self.command = m

    def pump(self, timeout_ms=0):
        """Handles incoming packets for timeout_ms (all of it: the pacing relies on it), then what is queued."""
        end = time.monotonic() + timeout_ms / 1000.0
        while True:
            left = end - time.monotonic()
            r, _, _ = select.select([self.rx], [], [], max(0.0, left))
            if r:
                self.receive()
            elif left <= 0:
                return

    def receive(self):
        """Every datagram waiting: a message on a channel listened to goes to its handler."""
        self.rx.receive(lambda ch, data: self.listen[ch](ch, data))

    # ---- payloads -------------------------------------------------------------------------------------
    def valid(self, ch):
        """A valid encoding of the channel's type (genuine values where known), its utime made unique."""
        self.serial += 1
        if ch == "STATE":
            m = self.t["STATE"].decode(self.state.encode())
        elif ch == "COMMAND" and self.command is not None:
            m = self.t["COMMAND"].decode(self.command.encode())
        else:
            m = self.t[ch]()
            if ch == "COMMAND":
                m.num_joints, m.torque = 6, [0.0] * 6
            elif ch == "TARGET":
                m.position, m.orientation, m.use_orientation = [0.1, 0.1, 0.5], [1, 0, 0, 0], False
            elif ch == "CONFIG":
                m.source, m.text = "injector", "{}"
            elif ch == "STATUS":
                m.scheme = m.variant = m.damping = m.task = "x"
        m.utime += self.serial
        return m.encode()

    def other_fp(self, ch):
        others = [v for k, v in self.fp.items() if k != ch]
        return self.rng.choice(others + [self.rng.getrandbits(63)])

    def joint_arrays(self, ch, base):
        if ch == "STATE":
            return [list(base.position), list(base.velocity), list(base.torque_applied)]
        return [list(base.torque)]

    def make(self, ch, cls):
        r = self.rng
        if cls == "random":
            while True:
                b = r.randbytes(r.randint(1, 600))
                if len(b) < 8 or struct.unpack(">q", b[:8])[0] not in self.fp.values():
                    return b
        if cls == "truncated":
            v = self.valid(ch)
            return v[: r.randint(0, len(v) - 1)]
        if cls == "fingerprint":
            v = self.valid(ch)
            return struct.pack(">q", self.other_fp(ch)) + v[8:]
        if ch == "TARGET":
            pos, q = [r.uniform(-1, 1) for _ in range(3)], [1.0, 0.0, 0.0, 0.0]
            if cls == "quaternion":
                s = r.choice([0.0, r.uniform(0.5, 0.999), r.uniform(1.001, 2.0)])
                v = [r.gauss(0, 1) for _ in range(4)]
                nv = math.sqrt(sum(x * x for x in v)) or 1.0
                q = [s * x / nv for x in v]
            else:
                bad = {"nan": math.nan, "inf": r.choice([math.inf, -math.inf]), "big": r.choice([1e308, -1e308])}[cls]
                which = r.randrange(7 if cls != "big" else 3)
                if which < 3:
                    pos[which] = bad
                else:
                    q[which - 3] = bad
            m = self.t["TARGET"]()
            m.utime, m.position, m.orientation, m.use_orientation = 1, pos, q, r.random() < 0.5
            return m.encode()
        # joint messages
        fp = self.fp[ch]
        base = self.state if ch == "STATE" else (self.command or self.t["COMMAND"]())
        if ch == "COMMAND" and self.command is None:
            base.num_joints, base.torque = 6, [0.0] * 6
        seq = base.seq if ch == "STATE" else base.state_seq
        self.serial += 1  # utime + serial: every payload distinct, even several made from one genuine message
        utime, flags = base.utime + self.serial, base.flags & ~self.t["STATE"].FLAG_RESEND
        arrays = self.joint_arrays(ch, base)
        nxt = self.state.seq + 1 if ch == "STATE" else self.state.seq
        if cls == "num_joints":
            n = r.choice([0, 1, 5, 7, 12])
            return enc_joint(ch, fp, utime, nxt, n, [[r.uniform(-1, 1) for _ in range(n)] for _ in arrays], flags)
        if cls == "huge":
            if r.random() < 2 / 3:
                n = r.choice([2**31 - 1, 10**6, -1])
                return enc_joint(ch, fp, utime, nxt, n, [[0.0] * 6 for _ in arrays], flags)
            n = 200
            return enc_joint(ch, fp, utime, nxt, n, [[r.uniform(-1, 1) for _ in range(n)] for _ in arrays], flags)
        if cls in ("nan", "inf", "big"):
            bad = {"nan": math.nan, "inf": r.choice([math.inf, -math.inf]), "big": r.choice([1e308, -1e308])}[cls]
            a = r.randrange(len(arrays))
            arrays[a][r.randrange(6)] = bad
            return enc_joint(ch, fp, utime, nxt, 6, arrays, flags)
        if cls == "dup":
            return enc_joint(ch, fp, utime, seq, 6, arrays, flags)
        if cls == "ooo":
            return enc_joint(ch, fp, utime, max(1, seq - r.randint(40, 200)), 6, arrays, flags)
        if cls == "future":
            return enc_joint(ch, fp, utime + FUTURE_US, nxt, 6, arrays, flags)
        raise ValueError(cls)

    # ---- run --------------------------------------------------------------------------------------------
    def run(self):
        a = self.a
        channels = [c.strip().upper() for c in a.channels.split(",") if c.strip()]
        for c in channels:
            if c not in CLASSES:
                raise SystemExit(f"inject: unknown channel {c} (one of {', '.join(CLASSES)})")
        t_end = time.monotonic() + a.wait_timeout
        while self.genuine_states < a.wait_states:
            if time.monotonic() > t_end:
                raise SystemExit(f"inject: only {self.genuine_states} genuine states in {a.wait_timeout:g} s")
            self.pump(50)
        plan = [(c, k) for c in channels for k in CLASSES[c] for _ in range(a.count)]
        self.rng.shuffle(plan)
        udp = None
        if a.raw_udp:
            m = re.match(r"udpm://([0-9.]+):(\d+)", a.lcm_url)
            udp = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            udp.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, 0)
            udp_addr = (m.group(1), int(m.group(2)))
            raw_at = set(self.rng.sample(range(len(plan)), min(a.raw_udp, len(plan))))
        period = 1.0 / a.rate
        t0 = time.monotonic()
        for i, (ch, cls) in enumerate(plan):
            delay = t0 + i * period - time.monotonic()
            if delay < -8 * period:  # fell behind (preempted): skip ahead rather than burst to catch up
                t0 -= delay + 8 * period
                delay = -8 * period
            self.pump(max(0.0, delay) * 1000.0)
            b = self.make(ch, cls)
            tries = 0
            while b in self.sent_bytes:  # every payload distinct, so the log check can find each one
                tries += 1
                if tries > 1000:
                    raise SystemExit(f"inject: cannot make a new {ch} {cls} payload")
                b = self.make(ch, cls)
            self.sent_bytes.add(b)
            self.lc.publish(self.p + CH.FAMILY + ch, b)
            self.counts.setdefault(ch, {}).setdefault(cls, 0)
            self.counts[ch][cls] += 1
            self.digests.setdefault(ch, []).append(hashlib.sha1(b).hexdigest())
            self.classes.setdefault(ch, []).append(cls)
            if udp is not None and i in raw_at:
                magic = self.rng.choice(RAW_MAGIC[a.raw_kind])
                raw = magic + self.rng.randbytes(self.rng.randint(0, 300))
                udp.sendto(raw, udp_addr)
                self.raw_udp += 1
                self.raw_lc02_short += magic == LC02 and len(raw) <= 8
        wall = time.monotonic() - t0
        total = sum(sum(v.values()) for v in self.counts.values())
        out = {"counts": self.counts, "total": total, "raw_udp": self.raw_udp,
               "raw_lc02_short": self.raw_lc02_short, "seconds": wall,
               "genuine_states_seen": self.genuine_states, "digests": self.digests, "classes": self.classes}
        if a.manifest:
            with open(a.manifest, "w") as f:
                json.dump(out, f)
        summary = {k: v for k, v in out.items() if k not in ("digests", "classes")}
        print(json.dumps(summary, sort_keys=True))
        return 0


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--lcm-url", required=True)
    p.add_argument("--channel-prefix", default="")
    p.add_argument("--channels", default="STATE,TARGET,COMMAND,STATUS,CONFIG")
    p.add_argument("--count", type=int, default=1000, help="messages per class and channel")
    p.add_argument("--rate", type=float, default=4000.0, help="messages per second")
    p.add_argument("--seed", type=int, default=7)
    p.add_argument("--manifest")
    p.add_argument("--wait-states", type=int, default=50)
    p.add_argument("--wait-timeout", type=float, default=10.0)
    p.add_argument("--raw-udp", type=int, default=0)
    p.add_argument("--raw-kind", choices=sorted(RAW_MAGIC), default="safe")
    p.add_argument("--build", default=os.environ.get("HDRAC_BUILD_DIR", "build"))
    args = p.parse_args(argv)
    return Injector(args, import_types(args.build)).run()


if __name__ == "__main__":
    sys.exit(main())
