"""A real-time run: both daemons on their own absolute-deadline loops, example 2 with HDRAC.

    test_realtime.py --rate HZ --duration S

Asserts that the plant ends the run, that (almost) every period published a state and was answered, that
the log replays bit for bit, and the tracking: the wrist centre comes to rest near the boundary point
nearest the target, as in lockstep. The counts a stall of the machine inflates are timing bounds
(tests/rt-evidence adds the machine's stalls to them); the strict figures (overruns per 1000 periods
against cyclictest, 4 kHz) are the bench's jitter section."""
import argparse
import math
import time

from e2e import bound, check, delivered, finish, launch, log_metrics, replay, workdir
from hdrac_tools import channels as CH

ap = argparse.ArgumentParser()
ap.add_argument("--rate", type=int, required=True)
ap.add_argument("--duration", type=float, required=True)
a = ap.parse_args()

d = workdir(f"realtime_{a.rate}hz")
log = f"{d}/example2-hdrac-{a.rate}hz.lcmlog"
dur = f"{a.duration:g}"
t_run = time.monotonic()
rc = launch("example2.yaml", log, "--scheme", "hdrac", "--realtime", "--rate", str(a.rate), "--duration", dur)
run = (t_run, time.monotonic())
check(rc == 0, f"launch --realtime --rate {a.rate} exits 0 (the log holds every message the launcher saw)")
m = log_metrics(log)
states = m["messages"].get(CH.STATE, 0)
periods = a.rate * a.duration
period_ms = 1e3 / a.rate
r = 0.1501
final = m["final_wrist_center_m"]
dist = math.dist(final, (-r / math.sqrt(2), r / math.sqrt(2), 0.8))
print(f"{states} states, controller overruns {m['overruns']}, unanswered {m['states_unanswered']}, "
      f"plant braking periods {m['plant_flags']['braking']}, compute p50/p99/max {m['compute_ns']} ns, "
      f"{dist * 1e3:.3f} mm from the nearest boundary point, speed RMS {m['joint_speed_rms_last_1s_rad_s']:.3g} rad/s")
# the plant ends the run itself, dur wall seconds after its first state: periods + 1 states, less the
# periods its loop skipped after a stall of the machine (counted as overruns): a timing bound below, an
# exact one above
check(states <= periods + 1, f"at most {a.rate} states per second for {dur} s, the plant ending the run: {states}")
check(states >= 0.95 * periods, f"at least 95 % of the {periods:.0f} periods published a state: {states}",
      bound=bound(0.05 * periods * period_ms, (periods - states) * period_ms, run))
# a stock (not PREEMPT_RT) kernel on a shared 2-core VM wakes up to ~3 ms late (docs/benchmarks.md): 1 % of the
# periods, plus the periods the machine's stalls took
allowed = 0.01 * periods
check(m["overruns"] <= allowed, f"controller overruns at most 1 % of the periods ({allowed:.0f}): {m['overruns']}",
      bound=bound(allowed * period_ms, m["overruns"] * period_ms, run))
# when jitter puts two states into one controller period the older one is skipped (the controller uses the
# newest); the controller's phase lock (controller.phase_lag) keeps its tick 0.3 ms (at most half a period)
# after the state's arrival, which left 0.1-1.5 % unanswered over 5 runs at 1 kHz (0.2-17 % with
# free-running loops)
check(m["states_unanswered"] <= 0.03 * states,
      f"at most 3 % of the states unanswered (the controller uses the newest): {m['states_unanswered']}",
      bound=bound(0.03 * states * period_ms, m["states_unanswered"] * period_ms, run))
# (in lockstep the wrist centre is within 1 mm after 3.1 s: the run's 6 s leave room for stalls it absorbs)
if delivered(states - m["states_unanswered"], periods, period_ms, run, "of the run"):
    check(dist < 1e-3, "HDRAC comes to rest within 1 mm of the boundary point nearest the target")
    check(m["joint_speed_rms_last_1s_rad_s"] < 0.02, "joint-speed RMS over the last second below 0.02 rad/s")
rc, out, text = replay(log)
check(rc == 0, f"the real-time log replays bit for bit ({text.strip()[:160]})")
# (commands whose state a stall of the machine took from the log are not compared)
compared = out.get("compared", 0)
check(compared > 0.85 * periods, f"the replay compared more than 85 % of the {periods:.0f} periods: {compared}",
      bound=bound(0.15 * periods * period_ms, (periods - compared) * period_ms, run))
finish()
