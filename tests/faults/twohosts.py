#!/usr/bin/env python3
"""Two hosts and a lossy network: the plant and the controller in two network namespaces joined by a veth
pair (nothing else in them: no route off the machine), multicast routed on the link, LCM ttl=1.

    twohosts.py --mode realtime|lockstep [--loss 10%] [--delay 1ms] [--port P]

The test creates both namespaces and the link (ip netns add, ip link add ... type veth), and removes them
on every exit path (finally, SIGTERM/SIGINT handlers). Each run is done twice, once without netem and once
with `tc netem loss L delay D` on both ends of the link (both directions), on scenarios/example2.yaml:
  realtime: 5 s wall at 3 ms. Asserts the lossy run converges like the lossless one: its final position
            error (mean over the last 0.3 s of HDRAC_STATUS) within REALTIME_ERROR_BOUND_M (5 mm) of the
            lossless run's final error, and every error of its last second within
            REALTIME_RANGE_BOUND_M (10 mm) of it, when both runs delivered their control periods (at least
            90 % of the states answered across the link: (1 - loss)^2 of them on the lossy one; a timing
            bound, since the machine's stalls take periods from a run); the lossless run at rest
            (joint-speed RMS over the last second < 0.05 rad/s), the lossy one not diverging (< 6 rad/s
            when it delivered its periods: with 1 ms delay joint 1 chatters at the boundary, see below;
            the plant's speed fault otherwise); the loss was real (gaps in the
            controller's answered seq as heard across the link).
  lockstep: 3 s simulated (plant.lockstep_timeout 20 ms so resends come quickly). Asserts the lossy run
            completed through resends (FLAG_RESEND > 0, no FLAG_FAULT) and that the plant's states, seq by
            seq (first publication of each), are byte-identical to the lossless run's.
The logger runs in the plant's namespace: it hears the plant locally and the controller over the link.
"""
import argparse
import os
import signal
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import faultlib as F  # noqa: E402
from hdrac_tools import channels as CH  # noqa: E402

REALTIME_ERROR_BOUND_M = 5e-3  # measured 0.2..1.7 mm off the lossless run over 4 runs
# When joint 1 chatters at the boundary (below; 1 run in 6 since the controller's phase lock) the wrist
# centre swings up to 6.1 mm (measured) about the same mean
REALTIME_RANGE_BOUND_M = 10e-3
PERIOD_MS = 3.0  # example2.yaml's controller.period
SPEED_RMS_BOUND = 0.05
SPEED_DIVERGENCE_BOUND = 6.0


def sh(*argv, check=True):
    r = subprocess.run(argv, capture_output=True, text=True)
    if check and r.returncode != 0:
        raise RuntimeError(f"{' '.join(argv)}: {r.stderr.strip()}")
    return r


def have_netem():
    """True when the kernel has the netem qdisc (tried on a scratch namespace's loopback)."""
    ns = f"hdracfq{os.getpid()}"
    sh("ip", "netns", "add", ns)
    try:
        return sh("ip", "netns", "exec", ns, "tc", "qdisc", "add", "dev", "lo", "root", "netem", "delay", "1ms",
                  check=False).returncode == 0
    finally:
        sh("ip", "netns", "del", ns, check=False)


class Link:
    """Namespaces P (plant) and C (controller). With netem: one veth pair P <-> C, netem on both ends.
    Without: P <-> R <-> C, two veth pairs, and relay.py in R drops and delays what it forwards."""

    def __init__(self, tag, netem):
        self.tag, self.use_netem = tag, netem
        self.p, self.c, self.r = f"hdracf{tag}p", f"hdracf{tag}c", f"hdracf{tag}r"
        self.vp, self.vc = f"hf{tag}p", f"hf{tag}c"
        self.vrp, self.vrc = f"hf{tag}rp", f"hf{tag}rc"
        self.made = []
        self.relay = None

    def up(self):
        names = (self.p, self.c) if self.use_netem else (self.p, self.c, self.r)
        for ns in names:
            sh("ip", "netns", "add", ns)
            self.made.append(ns)
            sh("ip", "-n", ns, "link", "set", "lo", "up")
        if self.use_netem:
            pairs = [(self.vp, self.p, "10.213.7.1/24", self.vc, self.c, "10.213.7.2/24")]
        else:
            pairs = [(self.vp, self.p, "10.213.1.1/24", self.vrp, self.r, "10.213.1.2/24"),
                     (self.vc, self.c, "10.213.2.1/24", self.vrc, self.r, "10.213.2.2/24")]
        for d1, n1, a1, d2, n2, a2 in pairs:
            sh("ip", "link", "add", d1, "type", "veth", "peer", "name", d2)
            for d, n, ad in ((d1, n1, a1), (d2, n2, a2)):
                sh("ip", "link", "set", d, "netns", n)
                sh("ip", "-n", n, "addr", "add", ad, "dev", d)
                sh("ip", "-n", n, "link", "set", d, "up")
        sh("ip", "-n", self.p, "route", "add", "224.0.0.0/4", "dev", self.vp)
        sh("ip", "-n", self.c, "route", "add", "224.0.0.0/4", "dev", self.vc)

    def lossy(self, loss, delay, port, wd):
        if self.use_netem:
            for ns, dev in ((self.p, self.vp), (self.c, self.vc)):
                sh("ip", "netns", "exec", ns, "tc", "qdisc", "replace", "dev", dev, "root", "netem", "loss", loss, "delay", delay)
        else:
            self.relay_out = os.path.join(wd, "relay.out")
            self.relay = subprocess.Popen(
                ["ip", "netns", "exec", self.r, sys.executable, os.path.join(F.HERE, "relay.py"), "--group", "239.255.76.67",
                 "--port", str(port), "--a", f"{self.vrp}:10.213.1.2", "--b", f"{self.vrc}:10.213.2.2",
                 "--loss", str(float(loss.rstrip("%")) / 100), "--delay", str(float(delay.rstrip("ms")) / 1000)],
                stdout=open(self.relay_out, "w"), stderr=subprocess.STDOUT)
            time.sleep(0.3)

    def lossless(self, port, wd):
        if not self.use_netem:
            self.lossy("0%", "0ms", port, wd)

    def clear(self):
        if self.use_netem:
            for ns, dev in ((self.p, self.vp), (self.c, self.vc)):
                sh("ip", "netns", "exec", ns, "tc", "qdisc", "del", "dev", dev, "root", check=False)
        elif self.relay is not None:
            self.relay.send_signal(signal.SIGTERM)
            self.relay.wait(5)
            self.relay = None
            with open(self.relay_out) as f:
                return f.read().strip()
        return ""

    def links(self, ns):
        out = sh("ip", "-n", ns, "-o", "link", "show").stdout
        return sorted(l.split(":")[1].strip().split("@")[0] for l in out.splitlines())

    def down(self):
        if self.relay is not None:
            self.relay.kill()
            self.relay.wait()
            self.relay = None
        for ns in self.made:
            sh("ip", "netns", "del", ns, check=False)
        self.made = []


def run_once(link, mode, u, wd, tag, seconds):
    log = os.path.join(wd, f"{tag}.lcmlog")
    scen = F.scenario("example2.yaml")
    sets = ["plant.lockstep_timeout=0.02"] if mode == "lockstep" else []
    logger = F.up(F.logger(wd, u, log, netns=link.p, name="logger-" + tag))
    ctl = F.start_controller("controller-" + tag, F.daemon_argv("controller", mode, u, scen, sets), wd, u, netns=link.c)
    plant_argv = F.daemon_argv("plant", mode, u, scen, sets) + ["--duration", str(seconds)]
    plant = F.Proc("plant-" + tag, plant_argv, wd, netns=link.p)
    plant.wait(timeout=seconds * 20 + 30)
    rc, ctl_rc = F.stop_all([plant, ctl], [logger])
    return log, rc, ctl_rc, plant, ctl


def window(states):
    """The CLOCK_MONOTONIC span of a real-time run's states (their utime is wall-clock)."""
    return F.mono_of_wall_us(states[0].utime), F.mono_of_wall_us(states[-1].utime)


def first_states(ev):
    out = {}
    for e in ev:
        if e.channel == CH.STATE and e.msg is not None and not e.msg.flags & F.FLAG_RESEND and e.msg.seq not in out:
            out[e.msg.seq] = e.data
    return out


def tail_figures(ev):
    """(mean position error over the last 0.3 s, joint-speed RMS over the last 1 s, (min, max) position
    error over the last 1 s, states, statuses)."""
    ss = [e for e in ev if e.channel == CH.STATUS and e.msg is not None]
    st = [e for e in ev if e.channel == CH.STATE and e.msg is not None]
    t_end = st[-1].utime
    last_err = [e.msg.position_error for e in ss if e.utime > t_end - 300_000]
    err = sum(last_err) / len(last_err) if last_err else float("inf")
    sec = [e.msg.position_error for e in ss if e.utime > t_end - 1_000_000] or [float("inf")]
    qd = [e.msg.velocity for e in st if e.utime > t_end - 1_000_000]
    rms = (sum(v * v for row in qd for v in row) / max(1, len(qd))) ** 0.5
    return err, rms, (min(sec), max(sec)), st, ss


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--mode", choices=["realtime", "lockstep"], required=True)
    ap.add_argument("--loss", default="10%")
    ap.add_argument("--delay", default="1ms")
    ap.add_argument("--port", type=int, default=F.PORT)
    a = ap.parse_args()
    name = f"twohosts.{a.mode}"
    T = F.Failures(name)
    wd = F.workdir(name)
    u = F.url(a.port, ttl=1)
    try:
        netem = have_netem()
    except RuntimeError as e:  # ip netns add needs real root (a user namespace's root cannot mount /run/netns)
        print(f"twohosts: skipped: cannot create network namespaces here ({e})", flush=True)
        sys.exit(77)
    T.figure("link", "tc netem on a veth pair" if netem else
             "veth pairs through a relay namespace (relay.py: the kernel has no sch_netem)")
    link = Link(f"{os.getpid() % 10000}{os.urandom(1).hex()}", netem)

    def on_signal(sig, _frame):
        link.down()
        sys.exit(128 + sig)

    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)
    try:
        link.up()
        lp, lc = link.links(link.p), link.links(link.c)
        T.check(lp == sorted(["lo", link.vp]) and lc == sorted(["lo", link.vc]),
                f"each host namespace holds only lo and its end of a veth pair ({lp}, {lc})")
        if not netem:
            lr = link.links(link.r)
            T.check(lr == sorted(["lo", link.vrp, link.vrc]), f"the relay namespace holds only lo and two veth ends ({lr})")
        seconds = 5 if a.mode == "realtime" else 3
        link.lossless(a.port, wd)
        log0, rc0, crc0, _, _ = run_once(link, a.mode, u, wd, "lossless", seconds)
        print("relay (lossless):", link.clear())
        link.lossy(a.loss, a.delay, a.port, wd)
        log1, rc1, crc1, plant1, ctl1 = run_once(link, a.mode, u, wd, "lossy", seconds)
        relay_counts = link.clear()
        print("relay (lossy):", relay_counts)
        if relay_counts:
            T.figure("relay_counts_lossy", relay_counts)
    finally:
        link.down()
    left = [ns for ns in sh("ip", "netns", "list").stdout.split() if ns.startswith("hdracf" + link.tag)]
    T.check(not left, f"namespaces removed ({left})")
    T.check(rc0 == 0 and rc1 == 0, f"the plant ended its runs with 0 (lossless {rc0}, lossy {rc1})")
    if rc1 != 0:
        print(plant1.output()[-2000:])
    T.check(crc0 == 0 and crc1 == 0, f"the controller exits 0 on SIGTERM (lossless {crc0}, lossy {crc1})")
    ev0, ev1 = F.read_log(log0), F.read_log(log1)
    if a.mode == "lockstep":
        s0, s1 = first_states(ev0), first_states(ev1)
        resends = sum(1 for e in ev1 if e.channel == CH.STATE and e.msg is not None and e.msg.flags & F.FLAG_RESEND)
        faults = sum(1 for e in ev1 if e.channel == CH.STATE and e.msg is not None and e.msg.flags & F.FLAG_FAULT)
        T.figure("lockstep_lossy_resends", resends)
        T.check(resends > 0 and faults == 0, f"the lossy run went through its resend path: {resends} resends, {faults} faults")
        T.check(len(s0) > 900, f"lossless run: {len(s0)} states")
        same = sum(1 for k in s0 if s1.get(k) == s0[k])
        T.figure("lockstep_identical_states", f"{same}/{len(s0)}")
        T.check(set(s0) == set(s1) and same == len(s0),
                f"states byte-identical seq by seq: {same} of {len(s0)} (lossy run has {len(s1)})")
    else:
        e0, r0, b0, st0, ss0 = tail_figures(ev0)
        e1, r1, b1, st1, ss1 = tail_figures(ev1)
        T.figure("realtime_final_error_lossless_m", e0)
        T.figure("realtime_final_error_lossy_m", e1)
        T.figure("realtime_error_range_last_1s_lossy_m", b1)
        T.figure("realtime_speed_rms_last_1s_lossless", round(r0, 5))
        T.figure("realtime_speed_rms_last_1s_lossy", round(r1, 5))
        cmd0 = [e for e in ev0 if e.channel == CH.COMMAND]
        cmd1 = [e for e in ev1 if e.channel == CH.COMMAND]
        T.figure("realtime_commands_heard_lossless_vs_lossy", f"{len(cmd0)}/{len(cmd1)}")
        # A command reaches the plant's side when its state crossed the link and it crossed back
        p = float(a.loss.rstrip("%")) / 100
        ok0 = T.delivered(len(cmd0), len(st0), PERIOD_MS, window(st0), "answered across the lossless link")
        ok1 = T.delivered(len(cmd1), len(st1) * (1 - p) ** 2, PERIOD_MS, window(st1),
                          f"answered across the lossy link ({1 - p:.2f} squared of them)")
        if ok0 and ok1:
            T.check(abs(e1 - e0) <= REALTIME_ERROR_BOUND_M,
                    f"lossy final error {e1:.6f} m within {REALTIME_ERROR_BOUND_M} m of the lossless {e0:.6f} m")
            dev = max(abs(b1[0] - e0), abs(b1[1] - e0))
            T.check(dev <= REALTIME_RANGE_BOUND_M,
                    f"lossy position error over the whole last second within {REALTIME_RANGE_BOUND_M} m of the lossless final error (off by {dev:.6f} m)")
        if ok0:
            T.check(r0 < SPEED_RMS_BOUND, f"lossless joint-speed RMS over the last second {r0:.4f} rad/s < {SPEED_RMS_BOUND}")
        # With 1 ms each way the command often misses the plant's next tick: the effective delay varies
        # between one and two periods, and at the N = 0 boundary joint 1 (which barely moves the wrist
        # centre there) chatters at about 2 rad/s RMS (measured; 10 % loss alone leaves it at 3e-4). The
        # task-space error stays bounded (above); this bound only says nothing diverges.
        # The chatter grows with the periods a stall takes from the run (6.25 rad/s RMS on a run that answered
        # 1096 of 1325 expected, 908 late wake-ups of the stall probe), so its bound is judged on a run that
        # delivered them; a divergence proper ends in the plant's speed fault (exit 3, checked above)
        if ok1:
            T.check(r1 < SPEED_DIVERGENCE_BOUND, f"lossy joint-speed RMS over the last second {r1:.3f} rad/s < {SPEED_DIVERGENCE_BOUND} (no divergence)")
        else:
            print(f"not judged: the chatter bound ({r1:.3f} rad/s RMS) on a run that did not deliver its periods; "
                  f"the plant ended without a speed fault ({rc1})", flush=True)
        # the loss was real: the controller's statuses (heard over the link) skip states it never got
        seqs = [e.msg.state_seq for e in ss1 if not e.msg.faults]
        gaps, missing = F.seq_gaps(seqs)
        held = sum(1 for e in st1 if e.msg.flags & F.FLAG_BRAKING)
        T.figure("realtime_lossy_status_gaps", gaps)
        T.figure("realtime_lossy_braking_states", held)
        T.check(gaps > 10, f"the lossy link lost messages: {gaps} gaps in the controller's answered seq")
    T.finish()


if __name__ == "__main__":
    main()
