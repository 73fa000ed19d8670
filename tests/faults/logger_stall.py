#!/usr/bin/env python3
"""Log integrity while every core stalls: a real-time pair at 1 kHz (example 2, controller.period 0.001) for
--seconds, recorded at once by hdrac-logger and by lcm-logger, both under the launcher's logger policy
(SCHED_FIFO 20), while on every CPU a spinner pinned there at SCHED_FIFO 50 (above the loggers, below the
daemons' 80) takes the CPU for --stall-ms (20 ms) every second, all CPUs at the same instant, and a busy
loop pinned there keeps it loaded at normal priority. `make soak` (scripts/soak.sh) runs it for 10 minutes.

    logger_stall.py --seconds S [--port P] [--out DIR] [--stall-ms MS] [--no-stall]

Asserts, from hdrac-logger's log and the daemons' own counts:
  - the plant accounts for every period of the run: states published + overruns counted = the periods;
  - HDRAC_STATE: seq 0..N-1 without a gap or a repeat, N being the states the plant says it published;
  - HDRAC_PLANT_STATUS: one per state, same seqs;
  - HDRAC_COMMAND: as many as HDRAC_TIMING ticks, none twice;
  - hdrac-logger reports no drop (ring, oversize, write, its socket), and no gap on its seq channels;
  - the plant ended the run itself (exit 0), the controller exits 0 on SIGTERM; the stalls happened.
Figures: the messages each logger lost in this one run (against the larger of the two logs per channel),
the stalls made, the largest gap between receive times in each log, the daemons' overruns. Exit 77 when
this process may not use SCHED_FIFO (no real-time stalls can be made).
"""
import argparse
import json
import os
import re
import struct
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import faultlib as F  # noqa: E402
from hdrac_tools import channels as CH  # noqa: E402
from hdrac_tools import harness  # noqa: E402

STALL_PRIORITY = 50  # above the loggers (harness.LOGGER_PRIORITY, 20), below the daemons (80)
assert harness.LOGGER_PRIORITY < STALL_PRIORITY < 80


def scan(log, last=None):
    """Per channel: [(seq or None, receive utime)], for the channels whose payload starts with utime, seq;
    `last` (a dict) gets the last payload of each channel."""
    import lcm
    out = {}
    for e in lcm.EventLog(log, "r"):
        d = e.data
        seq = struct.unpack_from(">q", d, 16)[0] if len(d) >= 24 else None
        out.setdefault(e.channel, []).append((seq, e.timestamp))
        if last is not None:
            last[e.channel] = d
    return out


def largest_gap_ms(events, channel=CH.STATE):
    """The largest gap between the logger's receive times of consecutive states (a state a millisecond)."""
    t = [ts for _, ts in events.get(channel, [])]
    return max((b - a for a, b in zip(t, t[1:])), default=0) / 1000.0


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=60)
    ap.add_argument("--port", type=int, default=F.PORT)
    ap.add_argument("--out", default=None)
    ap.add_argument("--stall-ms", type=float, default=20.0)
    ap.add_argument("--no-stall", action="store_true")
    a = ap.parse_args()
    began = time.monotonic()
    T = F.Failures("logger_stall")
    if not harness.can_fifo(STALL_PRIORITY):
        print("logger_stall: skipped: SCHED_FIFO is not permitted here (no real-time stalls can be made)", flush=True)
        sys.exit(77)
    wd = a.out or F.workdir("logger_stall")
    os.makedirs(wd, exist_ok=True)
    u = F.url(a.port)
    logs = {"hdrac-logger": os.path.join(wd, "hdrac-logger.lcmlog"), "lcm-logger": os.path.join(wd, "lcm-logger.lcmlog")}
    scen = F.scenario("example2.yaml")
    sets = ["controller.period=0.001"]
    loggers = [F.up(F.logger(wd, u, logs["hdrac-logger"], name="hdrac-logger", realtime=True), a.port),
               F.up(F.logger(wd, u, logs["lcm-logger"], name="lcm-logger", kind="lcm-logger"), a.port)]
    ctl = F.start_controller("controller", F.daemon_argv("controller", "realtime", u, scen, sets), wd, u, port=a.port)
    stallers = []
    if not a.no_stall:  # all in place before the run starts; the spinners stall in phase, once a second
        start = time.monotonic() + 1.0
        here = os.path.join(F.HERE, "stall.py")
        for cpu in sorted(os.sched_getaffinity(0)):
            stallers.append(F.Proc(f"stall-cpu{cpu}", [sys.executable, here, "--cpu", str(cpu), "--priority",
                                                        str(STALL_PRIORITY), "--stall-ms", str(a.stall_ms),
                                                        "--start", repr(start)], wd))
            stallers.append(F.Proc(f"busy-cpu{cpu}", [sys.executable, here, "--cpu", str(cpu), "--busy"], wd))
        if not F.wait_for(lambda: all("ready" in s.output() or not s.alive() for s in stallers), 30):
            sys.exit("the stallers did not start within 30 s")
    plant = F.Proc("plant", F.daemon_argv("plant", "realtime", u, scen, sets) + ["--duration", repr(a.seconds)], wd)
    t0 = time.monotonic()
    rc_p = plant.wait(timeout=a.seconds + 30)
    ended = rc_p is not None
    ctl_alive = ctl.alive()
    for s in stallers:
        s.stop()
    rc_p, rc_c = F.stop_all([plant, ctl], loggers, a.port)
    wall = time.monotonic() - t0
    T.check(ended and rc_p == 0, f"the plant ended the run itself after {a.seconds:g} s (exit {rc_p}, {wall:.1f} s wall)")
    T.check(ctl_alive and rc_c == 0, f"the controller ran to the end and exits 0 on SIGTERM ({rc_c})")
    m = re.search(r"done after (\d+) states .*?(\d+) overruns", plant.output())
    published, overruns = (int(m.group(1)), int(m.group(2))) if m else (-1, -1)

    stalls = [json.loads(s.output().strip().splitlines()[-1]) for s in stallers
              if s.name.startswith("stall") and s.output().strip()]
    if not a.no_stall:
        # that the stalls happened (a stall the host itself delayed past its second is skipped, not bursted):
        # the test's premise, not a judgement of the host
        T.check(len(stalls) == len(stallers) // 2 and all(s["stalls"] >= 0.9 * (a.seconds - 1) for s in stalls),
                f"every CPU stalled {a.stall_ms:g} ms once a second, in at least 90 % of the seconds: {stalls}")
        T.figure("stalls", stalls)

    # --- hdrac-logger: nothing lost ---------------------------------------------------------------------
    last = {}
    H = scan(logs["hdrac-logger"], last)
    states = [s for s, _ in H.get(CH.STATE, [])]
    gaps, missing = F.seq_gaps(states)
    repeats = sum(1 for x, y in zip(states, states[1:]) if y <= x)
    T.check(states == list(range(published)),
            f"hdrac-logger: HDRAC_STATE seq 0..{states[-1] if states else None}: {len(states)} of the plant's "
            f"{published} states, {gaps} gaps ({missing} missing), {repeats} repeats")
    pseq = [s for s, _ in H.get(CH.PLANT_STATUS, [])]
    T.check(pseq == states, f"hdrac-logger: HDRAC_PLANT_STATUS: {len(pseq)}, one per state with the same seq")
    cmds = [s for s, _ in H.get(CH.COMMAND, [])]
    ticks = len(H.get(CH.TIMING, []))
    T.check(len(cmds) == ticks and len(set(cmds)) == len(cmds),
            f"hdrac-logger: HDRAC_COMMAND: {len(cmds)} commands, HDRAC_TIMING says {ticks} ticks answered, "
            f"{len(cmds) - len(set(cmds))} twice")
    st = F.logger_stats(loggers[0])
    T.check(st is not None and st["dropped"]["total"] == 0,
            f"hdrac-logger reports no drop: {st['dropped'] if st else 'no summary'}")
    if st:
        for ch in (CH.STATE, CH.PLANT_STATUS):
            c = st["channels"].get(ch, {})
            T.check(c.get("gaps") == 0 and c.get("repeats") == 0,
                    f"hdrac-logger's own count on {ch}: {c.get('gaps')} gaps, {c.get('repeats')} repeats")
        T.figure("hdrac_logger_ring_high_water_mib", round(st["ring"]["high_water_bytes"] / 2**20, 3))

    # --- both loggers, one run ---------------------------------------------------------------------------
    L = scan(logs["lcm-logger"])
    reference = {ch: max(len(H.get(ch, [])), len(L.get(ch, []))) for ch in set(H) | set(L)}
    total = sum(reference.values())
    for name, ev in (("hdrac-logger", H), ("lcm-logger", L)):
        lost = {ch: reference[ch] - len(ev.get(ch, [])) for ch in sorted(reference) if reference[ch] > len(ev.get(ch, []))}
        T.figure(f"{name}_lost", f"{sum(lost.values())} of {total} messages in {a.seconds:g} s {lost or ''}".strip())
        T.figure(f"{name}_largest_receive_gap_ms", round(largest_gap_ms(ev), 1))
    T.figure("lcm_logger_reported_drops", F.logger_drops(loggers[1]))

    # --- the daemons meanwhile -------------------------------------------------------------------------
    ps = F.plant_status_t.decode(last[CH.PLANT_STATUS]) if CH.PLANT_STATUS in last else None
    # How many periods the host let the plant keep is the host's punctuality (a figure); the behaviour is
    # that every period of the run was either published or counted as an overrun, none hidden. The run ends
    # at the first tick at or after its end, so that tick's lateness may add periods past the duration.
    periods = round(1000 * a.seconds)
    late = ps.max_lateness_ns / 1e6 if ps else 0.0
    T.check(published > 0 and periods - 2 <= published + overruns <= periods + 2 + late,
            f"the plant accounts for every period of the run: {published} states published + {overruns} "
            f"overruns = {published + overruns} of {periods} (its largest lateness {late:.1f} ms)")
    T.figure("plant_states_per_1000_periods", round(1000 * published / periods, 1))
    cs = F.controller_status_t.decode(last[CH.STATUS]) if CH.STATUS in last else None
    fig = {"seconds": a.seconds, "states": len(states), "commands": len(cmds), "messages": total,
           "plant_overruns": ps.overruns if ps else None, "plant_braking_periods": ps.braking_periods if ps else None,
           "plant_stale_events": ps.stale_events if ps else None,
           "plant_max_lateness_ms": round(ps.max_lateness_ns / 1e6, 3) if ps else None,
           "controller_overruns": cs.overruns if cs else None, "controller_rejected": cs.rejected if cs else None,
           "log_bytes": os.path.getsize(logs["hdrac-logger"])}
    T.figure("run", fig)
    T.figure("test_wall_s", round(time.monotonic() - began, 1))
    T.finish()


if __name__ == "__main__":
    main()
