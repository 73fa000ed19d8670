#!/usr/bin/env python3
"""Garbage LCM fragments against a live real-time pair: LCM 1.5.3 trusts the header of every datagram with
its fragment magic "LC03" and sizes a reassembly buffer from the claimed message size, so such garbage
costs every LCM receiver time and, measured, messages (docs/reliability.md). The daemons cannot filter it
(it never reaches them); this test holds them to surviving it and recovering.

    lc03.py [--count N] [--seconds S] [--port P]

1 s of control, then N datagrams "LC03" + random bytes spread over S seconds to the LCM group and port,
then 1.5 s more. Asserts: both daemons alive and exit 0 on SIGTERM; over the last second (after the
garbage) at least 95 % of the plant's states answered by a command, no braking state, no fault in the
controller's status; and, as figures, what the burst cost (unanswered states and braking periods during it).
"""
import argparse
import os
import random
import re
import socket
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import faultlib as F  # noqa: E402
from hdrac_tools import channels as CH  # noqa: E402

PERIOD_MS = 3.0  # hold.yaml


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--count", type=int, default=500)
    ap.add_argument("--seconds", type=float, default=1.0)
    ap.add_argument("--port", type=int, default=F.PORT)
    a = ap.parse_args()
    T = F.Failures("lc03")
    wd = F.workdir("lc03")
    u = F.url(a.port)
    log = os.path.join(wd, "run.lcmlog")
    scen = os.path.join(F.HERE, "hold.yaml")
    logger = F.up(F.logger(wd, u, log), a.port)
    ctl = F.start_controller("controller", F.daemon_argv("controller", "realtime", u, scen), wd, u, port=a.port)
    plant = F.Proc("plant", F.daemon_argv("plant", "realtime", u, scen), wd)
    time.sleep(1.0)
    m = re.match(r"udpm://([0-9.]+):(\d+)", u)
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, 0)
    rng = random.Random(3)
    t_start = int(time.time() * 1e6)
    for i in range(a.count):
        s.sendto(b"LC03" + rng.randbytes(rng.randint(16, 300)), (m.group(1), int(m.group(2))))
        time.sleep(a.seconds / a.count)
    t_end = int(time.time() * 1e6)
    time.sleep(1.5)
    alive = ctl.alive() and plant.alive()
    rc_p, rc_c = F.stop_all([plant, ctl], [logger], a.port)
    T.check(alive, "both daemons alive after the garbage")
    T.check(rc_p == 0 and rc_c == 0, f"both exit 0 on SIGTERM (plant {rc_p}, controller {rc_c})")
    ev = F.read_log(log)
    st = [e for e in ev if e.channel == CH.STATE and e.msg is not None]
    cm = [e for e in ev if e.channel == CH.COMMAND and e.msg is not None]
    ss = [e for e in ev if e.channel == CH.STATUS and e.msg is not None]
    answered = {e.msg.state_seq for e in cm}
    during = [e for e in st if t_start <= e.utime <= t_end]
    T.figure("datagrams", a.count)
    T.figure("states_during_burst", len(during))
    T.figure("unanswered_during_burst", sum(1 for e in during if e.msg.seq not in answered))
    T.figure("braking_during_burst", sum(1 for e in during if e.msg.flags & F.FLAG_BRAKING))
    t_last = st[-1].utime if st else 0
    after = [e for e in st if e.utime > max(t_end + 300_000, t_last - 1_000_000)]
    unanswered = sum(1 for e in after if e.msg.seq not in answered)
    frac = 1 - unanswered / max(1, len(after))
    window = (F.mono_of_wall_us(after[0].utime) - 4 * PERIOD_MS / 1e3, F.mono_of_wall_us(after[-1].utime)) if after else (0, 0)
    T.check(len(after) > 100, f"after the garbage: {len(after)} states (> 100)")
    T.check(frac >= 0.95, f"after the garbage: {frac:.1%} of {len(after)} states answered (>= 95 %)",
            bound=F.bound(0.05 * len(after) * PERIOD_MS, unanswered * PERIOD_MS, window))
    # a stall of this shared VM (10..130 ms seen) makes the plant brake and the controller report a stale
    # state for a few periods whatever the input (about L / period - 3 of them for a stall of L ms): up to
    # 2 % of the second after the garbage is tolerated
    allowed = int(0.02 * len(after))
    brk = sum(1 for e in after if e.msg.flags & F.FLAG_BRAKING)
    T.check(brk <= allowed, f"after the garbage: {brk} braking states (tolerated: {allowed})",
            bound=F.bound((allowed + 3) * PERIOD_MS, (brk + 3) * PERIOD_MS, window))
    # up to the plant's last state: after it the plant is stopped (first) and the controller rightly says so
    flt = sum(1 for e in ss if after[0].utime < e.utime <= t_last and e.msg.faults) if after else 0
    T.check(flt <= allowed, f"after the garbage: {flt} statuses with a fault (tolerated: {allowed})",
            bound=F.bound((allowed + 3) * PERIOD_MS, (flt + 3) * PERIOD_MS, window))
    T.finish()


if __name__ == "__main__":
    main()
