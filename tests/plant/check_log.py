"""Checks the log of a plant run: HDRAC_CONFIG from the plant at start and once a second with its effective
configuration as JSON, HDRAC_STATE without seq gaps at the configured period, HDRAC_PLANT_STATUS after
every state. Usage: check_log.py LOG PERIOD_S MIN_SECONDS [--lockstep] [--states N]
With --lockstep: utime is simulation time (seq * period exactly), and HDRAC_CONFIG comes at utime 0 and at
the first state at or after every whole simulated second. --states N: exactly N states (seq 0..N-1)."""
import json
import os
import statistics
import sys

import lcm
from hdrac import config_t, joint_state_t, plant_status_t

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "support"))
import rtevidence  # noqa: E402
sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))), "tools"))
from hdrac_tools import channels as CH  # noqa: E402


def fail(msg, bound=None):
    """The first failed check ends the run; a timing bound (rtevidence.bound) says so for tests/rt-evidence."""
    log = rtevidence.CheckLog()
    log.check(False, f"check_log: {msg}", bound)
    sys.exit(log.finish_status())


log, period, min_s = sys.argv[1], float(sys.argv[2]), float(sys.argv[3])
lockstep = "--lockstep" in sys.argv[4:]
want_states = int(sys.argv[sys.argv.index("--states") + 1]) if "--states" in sys.argv else None
configs, states, statuses = [], [], []
for ev in lcm.EventLog(log, "r"):
    if ev.channel == CH.CONFIG:
        c = config_t.decode(ev.data)
        if c.source == "plant":  # (the controller publishes its own)
            configs.append((ev.timestamp, c))
    elif ev.channel == CH.STATE:
        states.append((ev.timestamp, joint_state_t.decode(ev.data)))
    elif ev.channel == CH.PLANT_STATUS:
        statuses.append(plant_status_t.decode(ev.data))
if not states:
    fail("no HDRAC_STATE in the log")
span = (states[-1][1].utime - states[0][1].utime) * 1e-6
if span < min_s:
    fail(f"states span {span:.2f} s < {min_s}")
seqs = [s.seq for _, s in states]
gaps = sum(1 for a, b in zip(seqs, seqs[1:]) if b != a + 1)
if gaps:
    fail(f"{gaps} seq gaps in HDRAC_STATE")
if want_states is not None and seqs != list(range(want_states)):
    fail(f"states seq {seqs[0]}..{seqs[-1]} ({len(seqs)}), expected 0..{want_states - 1}")
if lockstep:
    med = period
    bad = [s.seq for _, s in states if s.utime != s.seq * round(period * 1e6)]
    if bad:
        fail(f"{len(bad)} states whose utime is not seq * period (first seq {bad[0]})")
    cu = [c.utime for _, c in configs]
    # at utime 0, then with the first state at or after each whole simulated second
    pu = round(period * 1e6)
    want_cu = [-(-k * 1000000 // pu) * pu for k in range(int(states[-1][1].utime // 1000000) + 1)]
    if cu != want_cu:
        fail(f"HDRAC_CONFIG at utimes {cu}, expected {want_cu}")
else:
    dts = [(b[0] - a[0]) * 1e-6 for a, b in zip(states, states[1:])]
    med = statistics.median(dts)
    if abs(med - period) > 0.1 * period:
        fail(f"median state period {med * 1e3:.3f} ms, configured {period * 1e3:.3f} ms")
    # utime in real time is the wall clock (epoch microseconds), close to the logger's receive time.
    # the logger held up by a stall of the machine receives late: a timing bound
    ev_t, s = max(states, key=lambda x: abs(x[0] - x[1].utime))
    skew = abs(ev_t - s.utime) * 1e-6
    if skew > 0.05:
        w = (rtevidence.mono_of_wall_us(min(ev_t, s.utime)), rtevidence.mono_of_wall_us(max(ev_t, s.utime)))
        fail(f"state utime differs from the receive time by {skew:.3f} s", rtevidence.bound(50, skew * 1e3, w))
if len(statuses) < len(states) - 2:
    fail(f"{len(statuses)} plant statuses for {len(states)} states")
want = 1 + int(span)  # at start, then once a second
if len(configs) < want:
    fail(f"{len(configs)} HDRAC_CONFIG messages over {span:.2f} s, expected at least {want}")
cfg = json.loads(configs[0][1].text)
if abs(cfg["plant"]["physics_step"] - 0.00025) > 1e-15 or abs(cfg["controller"]["period"] - period) > 1e-15:
    fail(f"effective configuration: {cfg['plant']}")
print(f"check_log ({'lockstep' if lockstep else 'real time'}): {len(states)} states over {span:.2f} s, no seq gaps, median period {med * 1e3:.3f} ms, "
      f"{len(configs)} HDRAC_CONFIG (source plant, JSON, physics_step {cfg['plant']['physics_step']}), "
      f"{len(statuses)} plant statuses, last overruns {statuses[-1].overruns}, "
      f"max lateness {statuses[-1].max_lateness_ns / 1e6:.2f} ms")
