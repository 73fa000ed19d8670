#!/usr/bin/env python3
"""Makes a CPU unavailable, for the logger stall test.

    stall.py --cpu C --priority P --stall-ms MS [--period-s S] [--start T]   a real-time spinner
    stall.py --cpu C --busy                                                  a busy loop at normal priority

Pinned to CPU C (sched_setaffinity). The spinner runs at SCHED_FIFO priority P and, every S seconds from
the CLOCK_MONOTONIC instant T (so that spinners on several CPUs stall them at the same moment), spins for
MS milliseconds: nothing below priority P runs on that CPU meanwhile. Both print "ready" once pinned (and
at their priority); on SIGTERM the spinner prints one JSON line: the stalls made and their measured lengths.
The busy loop just spins, at the default scheduler.
"""
import argparse
import json
import os
import signal
import sys
import time

stop = False


def on_term(_sig, _frame):
    global stop
    stop = True


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--cpu", type=int, required=True)
    ap.add_argument("--priority", type=int, default=50)
    ap.add_argument("--stall-ms", type=float, default=20.0)
    ap.add_argument("--period-s", type=float, default=1.0)
    ap.add_argument("--start", type=float, default=None, help="CLOCK_MONOTONIC seconds of the first stall")
    ap.add_argument("--busy", action="store_true")
    a = ap.parse_args()
    signal.signal(signal.SIGTERM, on_term)
    os.sched_setaffinity(0, {a.cpu})
    if a.busy:
        print("ready", flush=True)
        n = 0
        while not stop:
            n += 1
        return 0
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(a.priority))
    except OSError as e:
        sys.exit(f"stall.py: SCHED_FIFO {a.priority} refused: {e}")
    print("ready", flush=True)
    t = a.start if a.start is not None else time.monotonic()
    lengths = []
    while not stop:
        while t <= time.monotonic():
            t += a.period_s
        try:
            time.sleep(t - time.monotonic())
        except ValueError:
            pass
        if stop:
            break
        t0 = time.monotonic()
        end = t0 + a.stall_ms / 1000.0
        while time.monotonic() < end:
            pass
        lengths.append(time.monotonic() - t0)
    print(json.dumps({"cpu": a.cpu, "stalls": len(lengths),
                      "mean_ms": round(1000 * sum(lengths) / len(lengths), 3) if lengths else 0,
                      "min_ms": round(1000 * min(lengths), 3) if lengths else 0}), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
