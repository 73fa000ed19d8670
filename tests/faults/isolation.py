#!/usr/bin/env python3
"""Isolation: two plant/controller pairs on one LCM URL with different --channel-prefix do not affect each
other.

    isolation.py [--port P]

Pair A (prefix ISO_A_, example 2, HDRAC) and pair B (prefix ISO_B_, example 2 with DARAC), lockstep,
3 s simulated. Each pair is run alone, then both at once on the same URL, one hdrac-logger recording
every channel. Asserts: each pair's HDRAC_STATE and HDRAC_COMMAND payloads in the shared run are byte-
identical, seq by seq, to its solo run (the first message of each seq), none missing from either log
(lockstep is deterministic, so any cross-talk that reached a daemon would change them), and a state the
plant resent after its answer wait ran out equals the first but for FLAG_RESEND; neither controller rejected anything and neither
plant rejected or dropped a
command (the other pair's traffic never reached their queues); every channel in the shared log carries one
of the two prefixes (but LCM's own LCM_SELF_TEST).
"""
import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import faultlib as F  # noqa: E402
from hdrac_tools import channels as CH  # noqa: E402

# Both paced at 600 periods per wall second (plant.lockstep_max_rate; the launcher's default too).
PAIRS = {"ISO_A_": ["controller.scheme=hdrac", "plant.lockstep_max_rate=600"],
         "ISO_B_": ["controller.scheme=darac", "plant.lockstep_max_rate=600"]}


def run(wd, u, prefixes, tag):
    log = os.path.join(wd, f"{tag}.lcmlog")
    logger = F.up(F.logger(wd, u, log, channels=".*", name="logger-" + tag))
    scen = F.scenario("example2.yaml")
    ctls, plants = [], []
    for p in prefixes:
        ctls.append(F.start_controller(f"controller-{tag}-{p}", F.daemon_argv("controller", "lockstep", u, scen, PAIRS[p], prefix=p),
                                       wd, u, prefix=p))
    for p in prefixes:
        plants.append(F.Proc(f"plant-{tag}-{p}", F.daemon_argv("plant", "lockstep", u, scen, PAIRS[p], prefix=p) + ["--duration", "3"], wd))
    for pl in plants:
        pl.wait(timeout=60)
    rcs = F.stop_all(plants + ctls, [logger])
    drops = F.logger_drops(logger)
    return log, rcs, drops


def first_and_repeats(ev, prefix, name, key):
    """The first message per seq (state) or answered seq (command), and the later ones as (key, payload),
    a repeated state's FLAG_RESEND bit cleared."""
    T_ = F.joint_state_t if name == CH.STATE else F.joint_torque_t
    first, repeats = {}, []
    for e in ev:
        if e.channel != prefix + name:
            continue
        m = T_.decode(e.data)
        k = getattr(m, key)
        if k not in first:
            first[k] = e.data
            continue
        if name == CH.STATE:
            m.flags &= ~F.FLAG_RESEND
        repeats.append((k, m.encode()))
    return first, repeats


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--port", type=int, default=F.PORT)
    a = ap.parse_args()
    T = F.Failures("isolation")
    wd = F.workdir("isolation")
    u = F.url(a.port)
    solo = {}
    for p in PAIRS:
        log, rcs, drops = run(wd, u, [p], "solo" + p.strip("_"))
        T.check(all(rc == 0 for rc in rcs), f"solo run {p}: exit codes {rcs}")
        T.check(drops == 0, f"solo run {p}: the logger dropped {drops} messages")
        solo[p] = F.read_log(log, p)
    log, rcs, drops = run(wd, u, list(PAIRS), "shared")
    T.check(all(rc == 0 for rc in rcs), f"shared run: exit codes {rcs}")
    T.check(drops == 0, f"shared run: the logger dropped {drops} messages")
    ev = F.read_log(log)
    for p in PAIRS:
        evp = [e for e in ev if e.channel.startswith(p)]
        for name, key in ((CH.STATE, "seq"), (CH.COMMAND, "state_seq")):
            (m0, r0), (m1, r1) = first_and_repeats(solo[p], p, name, key), first_and_repeats(evp, p, name, key)
            both = set(m0) & set(m1)
            same = sum(1 for k in both if m0[k] == m1[k])
            lost = len(set(m0) ^ set(m1))
            T.check(len(m0) > 900 and same == len(both) and lost == 0,
                    f"{p}{name}: {same} of {len(both)} messages in both runs identical (solo {len(m0)}, shared {len(m1)}, "
                    f"{lost} in one log only)")
            # a lockstep resend (the plant's answer wait ran out on a loaded machine) repeats its state with
            # FLAG_RESEND set, and the controller answers it again: the repeat is the first message, bit for bit
            # but for that flag
            bad = [k for k, x in r0 if x != m0[k]] + [k for k, x in r1 if x != m1[k]]
            T.check(not bad, f"{p}{name}: every repeat equals its first message but for FLAG_RESEND (differ: {bad[:5]})")
            T.figure(f"{p}{name}_repeats", {"solo": len(r0), "shared": len(r1)})
        from hdrac import controller_status_t, plant_status_t
        st = [controller_status_t.decode(e.data) for e in evp if e.channel == p + CH.STATUS]
        ps = [plant_status_t.decode(e.data) for e in evp if e.channel == p + CH.PLANT_STATUS]
        rej = max((s.rejected for s in st), default=-1)
        prej = max((s.rejected + s.dropped for s in ps), default=-1)
        T.check(rej == 0, f"{p} controller rejected {rej}")
        T.check(prej == 0, f"{p} plant rejected or dropped {prej} commands")
    # LCM_SELF_TEST: LCM's own start-up message, which every lcm_create sends once
    stray = sorted({e.channel for e in ev if not e.channel.startswith(tuple(PAIRS)) and e.channel != "LCM_SELF_TEST"})
    T.check(not stray, f"every channel of the shared run carries a pair's prefix (others: {stray})")
    T.figure("shared_run_channels", sorted({e.channel for e in ev}))
    T.finish()


if __name__ == "__main__":
    main()
