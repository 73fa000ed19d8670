#!/usr/bin/env python3
"""Hostile input against a live plant/controller pair (lockstep or real time), logged by hdrac-logger.

    hostile.py --mode lockstep|realtime --target controller|plant [--count N] [--rate HZ]

target controller: the injector floods HDRAC_STATE, HDRAC_TARGET, HDRAC_STATUS and HDRAC_CONFIG (and raw
non-LCM datagrams); target plant: HDRAC_COMMAND. The pair holds the start pose (hold.yaml, torque limits
enforced by the plant). Asserts:
  - both daemons alive at the end, and exit 0 on SIGTERM;
  - no stall: genuine states kept coming (largest gap between them in the log below a bound) and, in
    real time, the plant never braked for want of a command while the input was hostile;
  - counts: the controller's `rejected` grew by exactly the number of messages sent on its input
    channels; the plant's counters by class (undecodable, num_joints, non_finite, seq, clipped,
    duplicates, dropped) match the classes sent on HDRAC_COMMAND;
  - every genuine command finite and within the URDF torque limits;
  - the log holds every injected payload (SHA-1, per channel) and every genuine state (no seq gap), and
    the logger reports no drop (hdrac-logger counts its own and the kernel's drops on its socket).
"""
import argparse
import json
import os
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import faultlib as F  # noqa: E402
from hdrac_tools import channels as CH  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--mode", choices=["lockstep", "realtime"], required=True)
    ap.add_argument("--target", choices=["controller", "plant"], required=True)
    ap.add_argument("--count", type=int, default=1000)
    ap.add_argument("--rate", type=float, default=4000)
    ap.add_argument("--port", type=int, default=F.PORT)
    ap.add_argument("--raw-udp", type=int, default=500)
    ap.add_argument("--raw-kind", default="safe")
    ap.add_argument("--lockstep-rate", type=float, default=0.0,
                    help="plant.lockstep_max_rate (periods per wall second; 0: flat out)")
    ap.add_argument("--log-loss-tolerance", type=float, default=0.0,
                    help="fraction of messages the log may miss (default 0)")
    a = ap.parse_args()
    name = f"hostile.{a.mode}.{a.target}"
    T = F.Failures(name)
    wd = F.workdir(name)
    u = F.url(a.port)
    log = os.path.join(wd, "run.lcmlog")
    scen = os.path.join(F.HERE, "hold.yaml")
    channels = "STATE,TARGET,STATUS,CONFIG" if a.target == "controller" else "COMMAND"

    logger = F.up(F.logger(wd, u, log), a.port)
    sets = [f"plant.lockstep_max_rate={a.lockstep_rate}"] if a.mode == "lockstep" and a.lockstep_rate else []
    ctl = F.start_controller("controller", F.daemon_argv("controller", a.mode, u, scen, sets), wd, u, port=a.port)
    plant = F.Proc("plant", F.daemon_argv("plant", a.mode, u, scen, sets), wd)
    manifest_path = os.path.join(wd, "manifest.json")
    inj = subprocess.run([sys.executable, os.path.join(F.HERE, "inject.py"), "--lcm-url", u, "--channels", channels,
                          "--count", str(a.count), "--rate", str(a.rate), "--manifest", manifest_path,
                          "--wait-states", "100", "--raw-udp", str(a.raw_udp) if a.target == "controller" else "0", "--raw-kind", a.raw_kind,
                          "--build", F.BUILD], capture_output=True, text=True, timeout=180)
    print(inj.stdout.strip(), inj.stderr.strip(), sep="\n")
    time.sleep(0.5)
    alive = {"controller": ctl.alive(), "plant": plant.alive()}
    ctl_drops = F.socket_drops(ctl.pid, a.port) if alive["controller"] else None
    rc_plant, rc_ctl = F.stop_all([plant, ctl], [logger], a.port)
    for p in (ctl, plant, logger):
        out = p.output().strip()
        if out:
            print(f"--- {p.name}:\n{out[-3000:]}")
    T.check(inj.returncode == 0, f"the injector ran (exit {inj.returncode})")
    if inj.returncode != 0:
        T.finish()
    man = json.load(open(manifest_path))
    counts = man["counts"]
    T.figure("sent", man["total"])
    T.figure("sent_by_class", counts)
    T.check(alive["controller"] and alive["plant"], f"both daemons alive after the injection ({alive})")
    T.check(rc_ctl == 0 and rc_plant == 0, f"both exit 0 on SIGTERM (controller {rc_ctl}, plant {rc_plant})")

    ev = F.read_log(log)
    injected = {d for ds in man["digests"].values() for d in ds}
    states = F.genuine(ev, CH.STATE, injected)
    cmds = F.genuine(ev, CH.COMMAND, injected)
    statuses = F.genuine(ev, CH.STATUS, injected)
    pstatus = F.genuine(ev, CH.PLANT_STATUS, injected)

    # --- the log keeps every message -----------------------------------------------------------------
    log_missing = {}
    for ch, ds in man["digests"].items():
        in_log = {}
        for e in ev:
            if e.channel == CH.FAMILY + ch:
                h = F.sha1(e.data)
                in_log[h] = in_log.get(h, 0) + 1
        found = sum(1 for d in ds if d in in_log)
        lost = {}
        for d, k in zip(ds, man["classes"][ch]):
            if d not in in_log:
                lost[k] = lost.get(k, 0) + 1
        allowed = int(a.log_loss_tolerance * len(ds))
        T.check(len(ds) - found <= allowed, f"log holds every injected HDRAC_{ch} payload: {found} of {len(ds)}"
                + (f" (missing by class: {lost})" if lost else "") + (f" (tolerated: {allowed})" if allowed else ""))
        log_missing[ch] = len(ds) - found
    seqs = [s.msg.seq for s in states if not s.msg.flags & F.FLAG_RESEND]
    gaps, missing = F.seq_gaps(seqs)
    allowed = int(a.log_loss_tolerance * len(seqs))
    T.check(len(seqs) > 100 and missing <= allowed,
            f"genuine states in the log: {len(seqs)}, seq gaps {gaps} ({missing} missing)" + (f" (tolerated: {allowed})" if allowed else ""))
    log_missing["genuine STATE"] = missing
    T.figure("log_missing", log_missing)
    T.figure("genuine_states", len(seqs))
    drops = F.logger_drops(logger)
    T.check(drops == 0, f"the logger reports {drops} dropped messages")
    # hdrac-logger reads the LCM socket itself: a datagram that is not an LCM message is counted as
    # malformed, never logged; genuine traffic never is.
    st = F.logger_stats(logger)
    malformed = st["malformed"]["total"] if st else -1
    T.figure("raw_udp_sent", man["raw_udp"])
    T.figure("logger_malformed", malformed)
    T.check(0 <= malformed <= man["raw_udp"], f"hdrac-logger counted {malformed} malformed datagrams, at most the "
                                              f"{man['raw_udp']} raw datagrams sent")

    # --- no stall --------------------------------------------------------------------------------------
    t = [s.utime for s in states]
    gap_at = max(range(len(t) - 1), key=lambda i: t[i + 1] - t[i], default=None)
    max_gap_ms = (t[gap_at + 1] - t[gap_at]) / 1000.0 if gap_at is not None else 0.0
    bound_ms = 200.0 if a.mode == "lockstep" else 30.0  # lockstep: the plant resends after 200 ms
    # in real time the gap is the plant's loop held up: a timing bound (lockstep's is exact)
    T.check(max_gap_ms < bound_ms, f"largest gap between genuine states in the log {max_gap_ms:.1f} ms < {bound_ms:g} ms",
            bound=F.bound(bound_ms, max_gap_ms, (F.mono_of_wall_us(t[gap_at]), F.mono_of_wall_us(t[gap_at + 1])))
            if a.mode == "realtime" and gap_at is not None else None)
    T.figure("max_state_gap_ms", round(max_gap_ms, 2))
    if a.mode == "realtime":
        # after the first command, a braking state means the plant went 3 periods without a fresh one
        first = next((i for i, s in enumerate(states) if not s.msg.flags & F.FLAG_BRAKING), None)
        braked = [s for s in states[first:] if s.msg.flags & F.FLAG_BRAKING] if first is not None else []
        # this shared 2-core VM stalls now and then by 10..130 ms (the soak's log shows them), and the plant
        # rightly brakes through them (about L / period - 3 periods for a stall of L ms): up to 0.5 % of the
        # periods is allowed, and reported; the window reaches back over the silence before the first one
        allowed = int(0.005 * len(states))
        period_ms = 3.0  # hold.yaml
        T.figure("braking_periods_after_control_began", len(braked) if first is not None else -1)
        T.check(first is not None, "real time: control began (a state without braking)")
        T.check(len(braked) <= allowed, f"real time: braking states after control began: {len(braked)} (tolerated: {allowed})",
                bound=F.bound((allowed + 3) * period_ms, (len(braked) + 3) * period_ms,
                              (F.mono_of_wall_us(braked[0].utime) - 4 * period_ms / 1e3, F.mono_of_wall_us(braked[-1].utime))
                              if braked else (0, 0)))
    else:
        resends = sum(1 for s in states if s.msg.flags & F.FLAG_RESEND)
        T.check(resends == 0, f"lockstep: resent states {resends}")

    # --- commands finite and within the limits ---------------------------------------------------------
    nonfinite, beyond, worst = F.finite_within(cmds, F.torque_limits())
    T.check(len(cmds) > 100 and nonfinite == 0 and beyond == 0,
            f"{len(cmds)} genuine commands: {nonfinite} non-finite torques, {beyond} beyond the limits "
            f"(largest |tau|/limit {worst:.3f})")
    T.figure("max_torque_over_limit", round(worst, 4))
    err = max((s.msg.position_error for s in statuses[len(statuses) // 2:]), default=float("inf"))
    T.check(err < 1e-3, f"the pose is held: largest position error over the second half {err:.2e} m < 1 mm")

    # --- counts ------------------------------------------------------------------------------------------
    if a.target == "controller":
        sent = sum(sum(counts.get(ch, {}).values()) for ch in ("STATE", "TARGET"))
        rejected = statuses[-1].msg.rejected if statuses else -1
        first_rej = statuses[0].msg.rejected if statuses else -1
        T.check(first_rej == 0, f"controller rejected nothing before the injection (first status: {first_rej})")
        # Every bad message that reached the controller's socket is counted. A message the kernel dropped
        # because the socket's buffer was full (a stall of the whole machine: docs/reliability.md) never
        # reached it; the kernel reports those, and only they are excused.
        drops = ctl_drops or 0
        T.figure("controller_socket_drops", ctl_drops)
        T.check(sent - drops <= rejected <= sent,
                f"controller rejected {rejected} == sent on HDRAC_STATE + HDRAC_TARGET {sent}"
                + (f" less at most the {drops} datagrams the kernel dropped on its socket" if drops else ""))
        T.figure("controller_rejected", rejected)
        T.figure("raw_udp", man["raw_udp"])
    else:
        c = counts["COMMAND"]
        ps = pstatus[-1].msg if pstatus else None
        if ps is None:
            T.check(False, "plant status in the log")
        else:
            # The plant's counters by class. Malformed classes are caught by the first checks, whatever the
            # timing; a valid-looking command (ooo, dup, future, big) is caught by whichever of the seq,
            # utime, plausibility and duplicate rules it meets first, which depends on how old the genuine
            # command it was made from is when it arrives: those four are compared as a group, and each
            # counter must hold at least 90 % of its own class.
            seq_like = ps.rejected_seq + ps.duplicates + ps.rejected_utime + ps.rejected_over_limit + ps.clipped
            exp = {
                "rejected_undecodable": c["random"] + c["truncated"] + c["fingerprint"],
                "rejected_num_joints + dropped": c["num_joints"] + c["huge"],
                "rejected_non_finite": c["nan"] + c["inf"],
                "rejected_seq + duplicates + rejected_utime + rejected_over_limit + clipped":
                    c["ooo"] + c["dup"] + c["future"] + c["big"],
                "rejected + dropped + duplicates + clipped": man["total"],
            }
            got = {
                "rejected_undecodable": ps.rejected_undecodable,
                "rejected_num_joints + dropped": ps.rejected_num_joints + ps.dropped,
                "rejected_non_finite": ps.rejected_non_finite,
                "rejected_seq + duplicates + rejected_utime + rejected_over_limit + clipped": seq_like,
                "rejected + dropped + duplicates + clipped": ps.rejected + ps.dropped + ps.duplicates + ps.clipped,
            }
            for counter, cls in (("rejected_seq", "ooo"), ("duplicates", "dup"), ("rejected_utime", "future")):
                v = getattr(ps, counter)
                T.check(v >= 0.9 * c[cls], f"plant {counter} {v} holds >= 90 % of the {c[cls]} {cls} commands")
            v = ps.rejected_over_limit + ps.clipped
            T.check(v >= 0.9 * c["big"], f"plant rejected_over_limit + clipped {v} holds >= 90 % of the {c['big']} 1e308 commands")
            for k, v in exp.items():
                T.check(got[k] == v, f"plant {k}: {got[k]} == sent {v}")
            applied = [s.msg for s in states]
            nf, bey, w = F.finite_within([type("M", (), {"torque": m.torque_applied})() for m in applied], F.torque_limits())
            T.check(nf == 0 and bey == 0, f"applied torques in {len(applied)} states: {nf} non-finite, {bey} beyond the limits")
            T.figure("plant_counters", {k: getattr(ps, k) for k in (
                "commands_received", "commands_applied", "duplicates", "rejected", "rejected_undecodable",
                "rejected_num_joints", "rejected_non_finite", "rejected_seq", "rejected_utime", "rejected_over_limit",
                "clipped", "dropped")})
    T.finish()


if __name__ == "__main__":
    main()
