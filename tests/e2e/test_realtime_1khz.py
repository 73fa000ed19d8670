"""A real-time run at 1 kHz: both daemons on their own absolute-deadline loops, example 2 with HDRAC for
4 s of wall time. Asserts the overrun count, that (almost) every state was answered, and the tracking: the
wrist centre comes to rest near the boundary point nearest the target, as in lockstep."""
import math

from e2e import check, finish, launch, log_metrics, replay, workdir

d = workdir("realtime_1khz")
log = f"{d}/example2-hdrac-1khz.lcmlog"
check(launch("example2.yaml", log, "--scheme", "hdrac", "--realtime", "--rate", "1000", "--duration", "4") == 0,
      "launch --realtime --rate 1000 exits 0 (the log holds every message the launcher saw)")
m = log_metrics(log)
states = m["messages"].get("HDRAC_STATE", 0)
r = 0.1501
dist = math.dist(m["final_wrist_center_m"], (-r / math.sqrt(2), r / math.sqrt(2), 0.8))
print(f"{states} states, controller overruns {m['overruns']}, unanswered {m['states_unanswered']}, "
      f"plant braking periods {m['plant_flags']['braking']}, compute p50/p99/max {m['compute_ns']} ns, "
      f"{dist * 1e3:.3f} mm from the nearest boundary point, speed RMS {m['joint_speed_rms_last_1s_rad_s']:.3g} rad/s")
check(3800 <= states <= 4100, "about 1000 states per second for 4 s")
# a stock (not PREEMPT_RT) kernel on a shared 2-core VM wakes up to ~3 ms late (TOOLCHAIN.md): allow 1 %
check(m["overruns"] <= 0.01 * states, "controller overruns at most 1 % of the periods")
# when jitter puts two states into one controller period the older one is skipped (the controller uses the
# newest); the controller's phase lock (controller.phase_lag) keeps its tick 0.3 ms after the state's
# arrival, which left 0.1-1.5 % unanswered over 5 runs (0.2-17 % with free-running loops)
check(m["states_unanswered"] <= 0.03 * states, "at most 3 % of the states unanswered (the controller uses the newest)")
check(dist < 1e-3, "HDRAC comes to rest within 1 mm of the boundary point nearest the target")
check(m["joint_speed_rms_last_1s_rad_s"] < 0.02, "joint-speed RMS over the last second below 0.02 rad/s")
rc, out, text = replay(log)
check(rc == 0 and out.get("compared", 0) > 3500, f"the real-time log replays bit for bit ({text.strip()[:160]})")
finish()
