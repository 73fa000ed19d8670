#!/usr/bin/env python3
"""The soak (scripts/soak.sh, make soak): a real-time pair at 1 kHz logged by lcm-logger for --seconds,
then the log's integrity. Asserts, from the log alone and the daemons' own counters:
  - HDRAC_STATE: seq 0..N without a gap, no repeat, N + 1 states (every state the plant published);
  - HDRAC_PLANT_STATUS: one per state, same seqs;
  - HDRAC_COMMAND: as many as the controller's status count of answered ticks (its HDRAC_TIMING, one per
    command), none twice;
  - the logger reported no drop; both daemons alive to the end and exit 0 on SIGTERM.
Figures (JSON line): states, commands, overruns of both daemons, plant braking periods, duration.
"""
import argparse
import json
import os
import signal
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import faultlib as F  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=600)
    ap.add_argument("--port", type=int, default=F.PORT)
    ap.add_argument("--out", default=None)
    a = ap.parse_args()
    T = F.Failures("soak")
    wd = a.out or F.workdir("soak")
    os.makedirs(wd, exist_ok=True)
    u = F.url(a.port)
    log = os.path.join(wd, "soak.lcmlog")
    scen = F.scenario("example2.yaml")
    sets = ["controller.period=0.001"]
    logger = F.Proc("logger", F.logger_argv(u, log), wd)
    time.sleep(0.3)
    ctl = F.Proc("controller", F.daemon_argv("controller", "realtime", u, scen, sets), wd)
    time.sleep(0.3)
    plant = F.Proc("plant", F.daemon_argv("plant", "realtime", u, scen, sets), wd)
    t0 = time.monotonic()
    alive = True
    while time.monotonic() - t0 < a.seconds:
        time.sleep(min(1.0, a.seconds - (time.monotonic() - t0)) if a.seconds > time.monotonic() - t0 else 0)
        alive = alive and plant.alive() and ctl.alive()
        if not alive:
            break
    rc_p = plant.stop()
    time.sleep(0.2)
    rc_c = ctl.stop()
    time.sleep(0.5)
    logger.stop(signal.SIGINT)
    T.check(alive, f"both daemons alive for the whole {a.seconds:g} s")
    T.check(rc_p == 0 and rc_c == 0, f"both exit 0 on SIGTERM (plant {rc_p}, controller {rc_c})")
    drops = F.logger_drops(logger.output())
    T.check(drops == 0, f"the logger reported {drops} dropped messages")
    from hdrac import controller_timing_t
    states, pstat, cmds, timing, ss = [], [], [], 0, None
    import lcm
    for e in lcm.EventLog(log, "r"):
        ch = e.channel
        if ch == "HDRAC_STATE":
            states.append(F.joint_state_t.decode(e.data).seq)
        elif ch == "HDRAC_PLANT_STATUS":
            pstat.append(F.plant_status_t.decode(e.data))
        elif ch == "HDRAC_COMMAND":
            cmds.append(F.joint_torque_t.decode(e.data).state_seq)
        elif ch == "HDRAC_TIMING":
            timing += 1
        elif ch == "HDRAC_STATUS":
            ss = e.data
    gaps, missing = F.seq_gaps(states)
    repeats = sum(1 for x, y in zip(states, states[1:]) if y <= x)
    T.check(len(states) > 0 and states[0] == 0 and gaps == 0 and repeats == 0 and states[-1] == len(states) - 1,
            f"HDRAC_STATE seq 0..{states[-1] if states else None}: {len(states)} states, {gaps} gaps ({missing} missing), {repeats} repeats")
    pseq = [p.seq for p in pstat]
    T.check(pseq == states, f"HDRAC_PLANT_STATUS: {len(pseq)}, one per state with the same seq: {pseq == states}")
    T.check(len(cmds) == timing and len(set(cmds)) == len(cmds),
            f"HDRAC_COMMAND: {len(cmds)} commands, HDRAC_TIMING says {timing} ticks answered, {len(cmds) - len(set(cmds))} twice")
    last = pstat[-1] if pstat else None
    cst = F.controller_status_t.decode(ss) if ss else None
    fig = {"seconds": a.seconds, "states": len(states), "commands": len(cmds), "logger_drops": drops,
           "state_seq_gaps": gaps, "plant_overruns": last.overruns if last else None,
           "plant_braking_periods": last.braking_periods if last else None,
           "plant_stale_events": last.stale_events if last else None,
           "plant_max_lateness_ms": round(last.max_lateness_ns / 1e6, 3) if last else None,
           "controller_overruns": cst.overruns if cst else None, "controller_rejected": cst.rejected if cst else None,
           "log_bytes": os.path.getsize(log)}
    T.figure("soak", fig)
    print(json.dumps(fig), flush=True)
    T.finish()


if __name__ == "__main__":
    main()
