#!/usr/bin/env python3
"""A lossy, delaying multicast link in user space, for kernels without sch_netem (this VM's 6.18 kernel
has no netem qdisc: `tc qdisc add ... netem` says "Specified qdisc kind is unknown").

    relay.py --group G --port P --a IFACE_A:ADDR_A --b IFACE_B:ADDR_B --loss 0.10 --delay 0.001 [--seed S]

Runs in a middle namespace that holds two veth ends, one toward each host. Every UDP datagram to G:P that
arrives on one interface is, with probability 1 - loss, sent out of the other after `delay` seconds
(multicast TTL 1, no loopback), as netem loss L delay D would on the way. Prints its counts on SIGTERM.
"""
import argparse
import heapq
import json
import os
import random
import select
import signal
import socket
import struct
import sys
import time

SO_BINDTODEVICE = 25


def open_side(group, port, iface, addr):
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM, socket.IPPROTO_UDP)
    s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    s.setsockopt(socket.SOL_SOCKET, SO_BINDTODEVICE, iface.encode())
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
    s.bind(("", port))
    s.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP, struct.pack("4s4s", socket.inet_aton(group), socket.inet_aton(addr)))
    s.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_IF, socket.inet_aton(addr))
    s.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, 1)
    s.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_LOOP, 0)
    s.setblocking(False)
    return s


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--group", required=True)
    ap.add_argument("--port", type=int, required=True)
    ap.add_argument("--a", required=True)
    ap.add_argument("--b", required=True)
    ap.add_argument("--loss", type=float, default=0.10)
    ap.add_argument("--delay", type=float, default=0.001)
    ap.add_argument("--seed", type=int, default=11)
    ap.add_argument("--priority", type=int, default=79,
                    help="SCHED_FIFO priority when permitted (0: the default scheduler)")
    a = ap.parse_args()
    # A wire is not scheduled. At normal priority beside two SCHED_FIFO daemons on 2 cores this process
    # was held up for milliseconds now and then, so the link's delay was the host's mood, not --delay
    # (docs/reliability.md); just below the daemons it delays what it forwards by --delay.
    if a.priority > 0:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(a.priority))
        except (PermissionError, OSError):
            print("relay: SCHED_FIFO not permitted; the delay may vary with the machine's load", file=sys.stderr)
    rng = random.Random(a.seed)
    sa = open_side(a.group, a.port, *a.a.split(":"))
    sb = open_side(a.group, a.port, *a.b.split(":"))
    other = {sa: sb, sb: sa}
    name = {sa: "a_to_b", sb: "b_to_a"}
    counts = {k: {"in": 0, "dropped": 0, "out": 0} for k in name.values()}
    own = {sa.getsockname(), sb.getsockname()}
    pending = []  # (due, n, socket, data)
    n = 0
    stop = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    signal.signal(signal.SIGINT, lambda *_: stop.append(1))
    while not stop:
        now = time.monotonic()
        while pending and pending[0][0] <= now:
            _, _, s, data = heapq.heappop(pending)
            try:
                s.sendto(data, (a.group, a.port))
                counts[name[other[s]]]["out"] += 1
            except OSError:
                pass
        timeout = max(0.0, pending[0][0] - now) if pending else 0.05
        try:
            r, _, _ = select.select([sa, sb], [], [], timeout)
        except InterruptedError:
            continue
        for s in r:
            while True:
                try:
                    data, src = s.recvfrom(65536)
                except BlockingIOError:
                    break
                if src in own:
                    continue
                c = counts[name[s]]
                c["in"] += 1
                if rng.random() < a.loss:
                    c["dropped"] += 1
                    continue
                n += 1
                heapq.heappush(pending, (time.monotonic() + a.delay, n, other[s], data))
    print(json.dumps(counts), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
