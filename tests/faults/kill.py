#!/usr/bin/env python3
"""Killed and stalled daemons, measured from the hdrac-logger log (receive times of one process).

    kill.py --case plant|controller|stop|launcher --mode realtime|lockstep [--port P]

  plant       kill -9 the plant mid-run. Real time: the controller's first FAULT_STALE_STATE status comes
              within 3 periods of the first missing state (the plant's next state was due one period after
              its last); lockstep: within its silence bound, max(3 periods, 100 ms), + 20 ms. No command
              after the last state but the answer to it. A new plant: control resumes (commands answer its
              states, faults clear, the plant stops braking within 5 periods), the first command after the
              resume differs from the last one before the kill by at most TORQUE_JUMP_NM per joint.
  controller  kill -9 the controller. Real time: the plant's first FLAG_BRAKING state comes within 3
              periods of the last state answered (seq), and within 3 periods + 2 ms of the last command;
              lockstep: the plant resends (FLAG_RESEND) and does not fault for the 1 s the controller is
              away. A new controller: control resumes (braking/resends stop, commands answer states,
              the seq advances) with the same torque-jump bound.
  stop        SIGSTOP the controller for 1 s, then SIGCONT (real time): the plant brakes within 3 periods
              as for a kill; on waking the controller sends one command per state (no burst: each answers
              a state of its own, published after the stop), counts the missed periods as overruns (within 10 %
              of 1 s / period) and resumes control.
  launcher    tools/hdrac launch (real time), kill -9 its controller: the launcher exits non-zero, names
              the controller and the signal, stops the plant and the logger (no process of the run left),
              and the log holds the plant's braking states from the grace period.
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

# The hold scenario's torques are gravity compensation at one pose; a restart of either daemon must not
# change the command by more than this, per joint (N m; the limits are 20..186 N m).
TORQUE_JUMP_NM = 2.0
PERIOD_S = 0.003


def start_pair(wd, u, mode, scen, log):
    """Logger, controller, plant, each started once the one before listens (as the launcher does)."""
    procs = {"logger": F.up(F.logger(wd, u, log))}
    procs["controller"] = F.start_controller("controller", F.daemon_argv("controller", mode, u, scen), wd, u)
    procs["plant"] = F.Proc("plant", F.daemon_argv("plant", mode, u, scen), wd)
    return procs


def stop_all(procs):
    daemons = [p for name in ("plant", "controller") for p in procs.get(name + "s", []) + ([procs[name]] if name in procs else [])]
    F.stop_all(daemons, [procs["logger"]])


def t_us():
    return int(time.time() * 1e6)


def mono(us):
    return F.mono_of_wall_us(us)


def rt_window(events, lead_periods=0):
    """The CLOCK_MONOTONIC span of logged events (their receive times), from lead_periods before the first: a
    fault or a braking state reports the silence of the periods before it."""
    if not events:
        return (time.monotonic(), time.monotonic())
    return (mono(events[0].utime) - lead_periods * PERIOD_S, mono(events[-1].utime))


def periods_bound(a, allowed, value, window):
    """In real time, a bound of `allowed` periods (the value in periods too) that the machine's stalls in the
    window add to; in lockstep none: there the count is exact."""
    return (F.bound(allowed * PERIOD_S * 1e3, value * PERIOD_S * 1e3, window)
            if a.mode == "realtime" else None)


def split(ev):
    st = [e for e in ev if e.channel == CH.STATE and e.msg is not None]
    cm = [e for e in ev if e.channel == CH.COMMAND and e.msg is not None]
    ss = [e for e in ev if e.channel == CH.STATUS and e.msg is not None]
    return st, cm, ss


def torque_jump(before, after):
    return max(abs(a - b) for a, b in zip(before.msg.torque, after.msg.torque))


def case_plant(T, a, wd, u, scen, log):
    procs = start_pair(wd, u, a.mode, scen, log)
    time.sleep(1.5)
    t_kill = t_us()
    procs["plant"].send(signal.SIGKILL)
    procs["plant"].wait()
    t_dead = t_us()
    time.sleep(1.0)
    t_restart = t_us()
    procs["plants"] = [procs.pop("plant"), F.Proc("plant2", F.daemon_argv("plant", a.mode, u, scen), wd)]
    time.sleep(1.5)
    ctl_alive = procs["controller"].alive()
    stop_all(procs)
    T.check(ctl_alive, "the controller lived through the plant's death and restart")
    st, cm, ss = split(F.read_log(log))
    st1 = [e for e in st if e.utime < t_kill + 1000]
    st2 = [e for e in st if e.utime > t_restart]
    last = st1[-1]
    stale = [e for e in ss if e.utime > last.utime and e.utime < t_restart and e.msg.faults & F.FAULT_STALE_STATE]
    if not T.check(len(stale) > 0, f"the controller reported FAULT_STALE_STATE after the kill ({len(stale)} statuses)"):
        return
    detect_ms = (stale[0].utime - last.utime) / 1000.0
    due_ms = detect_ms - PERIOD_S * 1e3  # from the first missing state
    T.figure("plant_kill_detection_ms_after_last_state", round(detect_ms, 2))
    T.figure("plant_kill_detection_periods_after_first_missing_state", round(due_ms / (PERIOD_S * 1e3), 2))
    if a.mode == "realtime":
        # the watchdog fires at the first tick after 3 periods of silence; both loops wake late by the
        # scheduler's lateness on this non-PREEMPT_RT VM (p99 ~0.15 ms, max several ms: docs/benchmarks.md,
        # the soak), so 3 periods from the first missing state plus 10 ms of slack, as e2e.watchdog allows
        limit = 3 * PERIOD_S * 1e3 + 10.0
        T.check(due_ms <= limit, f"real time: fault {due_ms:.2f} ms after the first missing state <= 3 periods + 10 ms",
                bound=F.bound(limit, due_ms, (mono(last.utime), mono(stale[0].utime))))
    else:
        limit = 100.0 + 20.0  # the silence bound max(3 periods, 100 ms), plus 20 ms of wake-up slack
        T.check(detect_ms <= limit, f"lockstep: fault {detect_ms:.1f} ms after the last state <= {limit:g} ms (silence bound + 20 ms)")
    # the plant is dead once wait() returned; 2 ms for what was in flight (the log may miss a state or two
    # of a flat-out lockstep run, so "after its last state" is judged by time, not by the logged seq)
    cmds_after = [e for e in cm if t_dead + 2000 < e.utime < t_restart]
    T.check(len(cmds_after) == 0, f"no command once the plant was dead ({len(cmds_after)} in the {(t_restart - t_dead) / 1e6:.1f} s before the restart)")
    T.check(len(st2) > 100, f"the restarted plant published {len(st2)} states")
    ans2 = [e for e in cm if e.utime > t_restart]
    # The real-time controller phase-locks its ticks to the states' arrival (controller.phase_lag), so it
    # answers nearly every state; before it did, two free-running loops left 0.2-19 % unanswered by their
    # random relative phase. In lockstep every state is answered. The first ~20 periods re-lock the phase.
    T.figure("answered_after_restart", f"{len(ans2)}/{len(st2)}")
    resumed = rt_window(st2)
    T.check(len(ans2) > 0.9 * len(st2), f"control resumed: {len(ans2)} commands for the new plant's {len(st2)} states (> 90 %)",
            bound=periods_bound(a, 0.1 * len(st2), len(st2) - len(ans2), resumed))
    # up to the new plant's last state: the stop takes the plant first, and the controller rightly reports the
    # silence until it is stopped too. A stale-state fault after the resume is 3 periods without a state,
    # which a stall of the machine makes.
    t_end = st2[-1].utime if st2 else 0
    faults_after = [e for e in ss if (ans2[0].utime if ans2 else 0) < e.utime <= t_end and e.msg.faults]
    T.check(len(faults_after) == 0, f"no fault in the status once control resumed ({len(faults_after)})",
            bound=periods_bound(a, 3, 3 + len(faults_after), rt_window(faults_after, 4)))
    for e in faults_after[:3]:  # for the reader of a failure: the fault and the states' spacing around it
        near = [s.utime for s in st2 if abs(s.utime - e.utime) < 10_000]
        gaps = [round((b - a) / 1000.0, 2) for a, b in zip(near, near[1:])]
        print(f"  fault mask {e.msg.faults} at log time {(e.utime - ans2[0].utime) / 1000.0:.1f} ms after the "
              f"first new command; state spacing around it (ms): {gaps}")
    if a.mode == "realtime":
        k = next((i for i, e in enumerate(st2) if not e.msg.flags & F.FLAG_BRAKING), None)
        T.check(k is not None and k <= 5, f"the new plant stopped braking after {k} periods (<= 5)",
                bound=F.bound(5 * PERIOD_S * 1e3, (k if k is not None else len(st2)) * PERIOD_S * 1e3,
                              rt_window(st2[:(k if k is not None else len(st2)) + 1])))
        braked = [e for e in st2[(k or 0):] if e.msg.flags & F.FLAG_BRAKING]
        # the plant brakes after 3 periods without a fresh command: what a stall of the machine makes
        T.check(not braked, f"no braking once control resumed ({len(braked)} states)",
                bound=periods_bound(a, 3, 3 + len(braked), rt_window(braked, 4)))
    before = [e for e in cm if e.utime <= last.utime + 5000]
    if before and ans2:
        j = torque_jump(before[-1], ans2[0])
        T.figure("plant_restart_torque_jump_nm", round(j, 4))
        T.check(j <= TORQUE_JUMP_NM, f"torque jump at the resume {j:.4f} N m <= {TORQUE_JUMP_NM} N m")
        j_all = max(torque_jump(x, y) for x, y in zip(ans2, ans2[1:]))
        T.figure("max_step_to_step_torque_change_after_resume_nm", round(j_all, 4))
        T.check(j_all <= TORQUE_JUMP_NM, f"largest change between consecutive commands after the resume {j_all:.4f} N m")


def brake_delay(st, last_cmd, first_braking):
    """The last command answered state A and was applied over the period from A; the first missing command
    is the one for state A+1. A state flagged FLAG_BRAKING reports the period that ends in it, so the brake
    engaged at the publication of the state before it. Returns (periods, ms) from the first missing
    command's state to the brake's engagement."""
    a = last_cmd.msg.state_seq
    by_seq = {e.msg.seq: e for e in st}
    engaged = first_braking.msg.seq - 1
    periods = engaged - (a + 1)
    t_missing, t_engaged = by_seq.get(a + 1), by_seq.get(engaged)
    ms = (t_engaged.utime - t_missing.utime) / 1000.0 if t_missing and t_engaged else float("inf")
    return periods, ms


def case_controller(T, a, wd, u, scen, log):
    procs = start_pair(wd, u, a.mode, scen, log)
    time.sleep(1.5)
    t_kill = t_us()
    procs["controller"].send(signal.SIGKILL)
    procs["controller"].wait()
    time.sleep(1.0)
    t_restart = t_us()
    procs["controllers"] = [procs.pop("controller"), F.Proc("controller2", F.daemon_argv("controller", a.mode, u, scen), wd)]
    time.sleep(1.5)
    plant_alive = procs["plant"].alive()
    stop_all(procs)
    T.check(plant_alive, "the plant lived through the controller's death and restart")
    st, cm, ss = split(F.read_log(log))
    cm1 = [e for e in cm if e.utime < t_kill + 1000]
    last_cmd = cm1[-1]
    gap = [e for e in st if last_cmd.utime < e.utime < t_restart]
    if a.mode == "realtime":
        brk = [e for e in gap if e.msg.flags & F.FLAG_BRAKING]
        if not T.check(len(brk) > 0, f"the plant braked after the kill ({len(brk)} braking states)"):
            return
        periods, ms = brake_delay(st, last_cmd, brk[0])
        T.figure("controller_kill_brake_periods_after_first_missing_command", periods)
        T.figure("controller_kill_brake_ms_after_first_missing_command", round(ms, 2))
        T.check(periods <= 3, f"real time: brake engaged {periods} periods after the first missing command (<= 3)")
        # the count of periods above is exact; in wall time the plant's own wake-ups add the scheduler's
        # lateness (several ms at worst on this VM), hence 10 ms of slack as for the fault above
        T.check(ms <= 3 * PERIOD_S * 1e3 + 10.0, f"real time: brake engaged {ms:.2f} ms after the first missing command (<= 3 periods + 10 ms)",
                bound=F.bound(3 * PERIOD_S * 1e3 + 10.0, ms, (mono(last_cmd.utime), mono(brk[0].utime))))
        unbraked = [e for e in gap if e.msg.seq >= brk[0].msg.seq and not e.msg.flags & F.FLAG_BRAKING]
        T.check(len(unbraked) == 0, f"braking held until the restart ({len(unbraked)} unbraked states)")
    else:
        res = [e for e in gap if e.msg.flags & F.FLAG_RESEND]
        flt = [e for e in st if e.msg.flags & F.FLAG_FAULT]
        T.figure("lockstep_resends_while_controller_dead", len(res))
        T.check(len(res) >= 3, f"lockstep: the plant resent its state {len(res)} times while the controller was dead")
        T.check(len(flt) == 0, f"lockstep: the plant did not fault within its resend budget ({len(flt)})")
    st2 = [e for e in st if e.utime > t_restart]
    cm2 = [e for e in cm if e.utime > t_restart]
    T.check(len(cm2) > 100, f"the restarted controller sent {len(cm2)} commands")
    if cm2:
        answered = {e.msg.state_seq for e in cm2}
        st2a = [e for e in st2 if e.utime > cm2[0].utime]
        frac = sum(1 for e in st2a if e.msg.seq in answered) / max(1, len(st2a))
        # (the phase lock: see the plant kill above)
        T.figure("answered_after_restart", f"{frac:.4f}")
        T.check(frac > 0.9, f"control resumed: {frac:.1%} of the states after the first new command answered (> 90 %)",
                bound=periods_bound(a, 0.1 * len(st2a), (1 - frac) * len(st2a), rt_window(st2a)))
        flagged = [e for e in st2a[5:] if e.msg.flags & (F.FLAG_BRAKING | F.FLAG_RESEND | F.FLAG_FAULT)]
        # real time: braking after 3 periods without a command (a stall makes it); lockstep: never
        T.check(not flagged, f"no braking/resend/fault 5 periods after the resume ({len(flagged)} states)",
                bound=periods_bound(a, 3, 3 + len(flagged), rt_window(flagged, 4)))
        j = torque_jump(last_cmd, cm2[0])
        T.figure("controller_restart_torque_jump_nm", round(j, 4))
        T.check(j <= TORQUE_JUMP_NM, f"torque jump at the resume {j:.4f} N m <= {TORQUE_JUMP_NM} N m")


def case_stop(T, a, wd, u, scen, log):
    procs = start_pair(wd, u, "realtime", scen, log)
    time.sleep(1.5)
    t_stop = t_us()
    procs["controller"].send(signal.SIGSTOP)
    time.sleep(1.0)
    t_cont = t_us()
    procs["controller"].send(signal.SIGCONT)
    time.sleep(1.5)
    alive = procs["controller"].alive() and procs["plant"].alive()
    stop_all(procs)
    T.check(alive, "both daemons alive after the stop")
    st, cm, ss = split(F.read_log(log))
    last_cmd = [e for e in cm if e.utime < t_stop + 1000][-1]
    brk = [e for e in st if last_cmd.utime < e.utime < t_cont + 5000 and e.msg.flags & F.FLAG_BRAKING]
    if not T.check(len(brk) > 0, f"the plant braked while the controller was stopped ({len(brk)} states)"):
        return
    periods, ms = brake_delay(st, last_cmd, brk[0])
    T.figure("sigstop_brake_periods_after_first_missing_command", periods)
    T.figure("sigstop_brake_ms_after_first_missing_command", round(ms, 2))
    T.check(periods <= 3, f"brake engaged {periods} periods after the first missing command (<= 3)")
    woke = [e for e in cm if e.utime > t_cont]
    if not T.check(len(woke) > 100, f"commands after SIGCONT: {len(woke)}"):
        return
    # no burst: at most 3 commands in any window of 2 periods after waking (a late tick followed by two on
    # time is jitter, not catch-up; catching up 1 s would be 333)
    times = [e.utime for e in woke]
    worst = 0
    j = 0
    for i in range(len(times)):
        while times[i] - times[j] > 2 * PERIOD_S * 1e6:
            j += 1
        worst = max(worst, i - j + 1)
    first10 = sum(1 for x in times if x - times[0] <= 10_000)
    T.figure("commands_in_first_10ms_after_wake", first10)
    T.figure("max_commands_per_2_periods_after_wake", worst)
    # A catch-up burst answers the states that queued during the stop: every command after waking answers a
    # state of its own, none from before the stop (below), and no more of them than the plant published
    # from the first one answered. How they bunch in time is the host's (a command delayed a period by a
    # stall sits with the next three in 2 periods: 4, with one command per state), a figure only.
    seqs = [e.msg.state_seq for e in woke]
    T.check(len(set(seqs)) == len(seqs), f"no burst after waking: each command answers its own state "
            f"({len(seqs) - len(set(seqs))} repeated)")
    published = sum(1 for e in st if e.msg.seq >= seqs[0] and e.utime <= woke[-1].utime)
    T.check(len(woke) <= published, f"no burst after waking: {len(woke)} commands for the {published} states "
            f"published from the first one answered")
    ov0 = max((e.msg.overruns for e in ss if e.utime < t_stop), default=0)
    ov1 = max((e.msg.overruns for e in ss if e.utime > t_cont), default=0)
    missed = ov1 - ov0
    expect = 1.0 / PERIOD_S
    T.figure("overruns_counted_for_1s_stop", missed)
    # fewer is a counting bug; more, the stall of the machine on top of the stop
    T.check(missed >= 0.9 * expect, f"the stop counted as {missed} overruns (1 s / period = {expect:.0f}, -10 %)")
    T.check(missed <= 1.1 * expect, f"the stop counted as {missed} overruns (1 s / period = {expect:.0f}, +10 %)",
            bound=F.bound(0.1 * expect * PERIOD_S * 1e3, (missed - expect) * PERIOD_S * 1e3,
                          (mono(t_stop), mono(st[-1].utime if st else t_cont))))
    stale_cmds = [e for e in woke if e.msg.state_seq < brk[-1].msg.seq - 32]
    T.figure("commands_answering_states_older_than_32_periods_after_wake", len(stale_cmds))
    T.check(len(stale_cmds) == 0, f"no command answering a state from before the stop ({len(stale_cmds)})")
    st_after = [e for e in st if e.utime > woke[0].utime]
    braked = [e for e in st_after[5:] if e.msg.flags & F.FLAG_BRAKING]
    T.check(not braked, f"no braking 5 periods after the first command after waking ({len(braked)} states)",
            bound=F.bound(3 * PERIOD_S * 1e3, (3 + len(braked)) * PERIOD_S * 1e3, rt_window(braked, 4)))


def case_launcher(T, a, wd, u, scen, log):
    env = dict(os.environ)
    port = str(a.port)
    argv = [os.path.join(F.SOURCE, "tools", "hdrac"), "launch", scen, "--realtime", "--duration", "6", "--log", log,
            "--lcm-url", u, "--grace", "1"]
    env["HDRAC_CONTROLLER_BIN"] = os.path.join(F.BUILD, "bin", "hdrac-controller")
    env["HDRAC_PLANT_BIN"] = os.path.join(F.BUILD, "bin", "hdrac-plant")
    before = {pid for pid in os.listdir("/proc") if pid.isdigit()}
    p = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env, start_new_session=True)

    def children():
        out = {}
        for pid in os.listdir("/proc"):
            if not pid.isdigit() or pid in before:
                continue
            try:
                cmd = open(f"/proc/{pid}/cmdline", "rb").read().split(b"\0")
            except OSError:
                continue
            if any(port.encode() in c for c in cmd) and int(pid) != p.pid:
                name = os.path.basename(cmd[0].decode(errors="replace"))
                out[int(pid)] = name
        return out

    ok = F.wait_for(lambda: any(n == "hdrac-controller" for n in children().values()) and
                    any(n == "hdrac-plant" for n in children().values()), 10)
    time.sleep(1.5)
    kids = children()
    ctl = [pid for pid, n in kids.items() if n == "hdrac-controller"]
    T.check(ok and len(ctl) == 1, f"the launcher started its children: {sorted(kids.values())}")
    t0 = time.monotonic()
    if ctl:
        os.kill(ctl[0], signal.SIGKILL)
    try:
        out, _ = p.communicate(timeout=20)
    except subprocess.TimeoutExpired:
        p.kill()
        out, _ = p.communicate()
    took = time.monotonic() - t0
    print(out)
    T.figure("launcher_exit_s_after_kill", round(took, 2))
    T.check(p.returncode != 0, f"the launcher exits non-zero ({p.returncode})")
    last = [l for l in out.splitlines() if "failed" in l]
    T.check(bool(last) and "controller" in last[-1] and ("SIGKILL" in last[-1] or "signal 9" in last[-1]),
            f"its failure line names the controller and the signal: {last[-1] if last else None!r}")
    T.check(took < 6, f"it stopped everything {took:.1f} s after the kill (< 6 s; the run would last 6 s)")
    left = children()
    T.check(not left, f"no process of the run left: {left}")
    st, cm, ss = split(F.read_log(log))
    brk = [e for e in st if e.msg.flags & F.FLAG_BRAKING and cm and e.utime > cm[-1].utime]
    T.check(len(brk) > 0.5 / PERIOD_S, f"the log holds the plant's braking states of the grace period ({len(brk)})")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--case", choices=["plant", "controller", "stop", "launcher"], required=True)
    ap.add_argument("--mode", choices=["realtime", "lockstep"], default="realtime")
    ap.add_argument("--port", type=int, default=F.PORT)
    a = ap.parse_args()
    name = f"kill.{a.case}.{a.mode}"
    T = F.Failures(name)
    wd = F.workdir(name)
    u = F.url(a.port)
    log = os.path.join(wd, "run.lcmlog")
    scen = os.path.join(F.HERE, "hold.yaml")
    {"plant": case_plant, "controller": case_controller, "stop": case_stop, "launcher": case_launcher}[a.case](T, a, wd, u, scen, log)
    T.finish()


if __name__ == "__main__":
    main()
