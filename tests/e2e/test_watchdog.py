"""The controller's watchdog, real time at 1 kHz: stop the plant (SIGTERM) mid-run and check the fault and
that commands stop; start a new plant and check that control resumes, and that the first command after
the resume is bit-identical to the first command of the run (same start state: no hidden state, no jump).
Then a third plant starts while the controller itself is held (SIGSTOP) until 30 ms after that plant's
first state, as a stall of the machine can hold it: the controller must take up the restarted sequence
from the backlog it wakes to (not discard it as older than the second plant's states)."""
import os
import signal
import subprocess
import threading
import time

import lcm

from e2e import BIN, ROOT, URL, bound, check, finish
from hdrac import controller_status_t, joint_state_t, joint_torque_t
from hdrac_tools import channels as CH

PERIOD = 0.001
cfg = os.path.join(ROOT, "scenarios", "example2.yaml")
common = ["--config", cfg, "--realtime", "--lcm-url", URL, "--set", f"controller.period={PERIOD}"]

events = []  # (recv monotonic s, channel, decoded)
lock = threading.Lock()
# This listener times the watchdog. At normal priority, beside two SCHED_FIFO daemons on 2 cores, it heard
# messages up to 6 ms late now and then, which made a fault on time look early. Above the daemons (when
# permitted) it hears them as they come; LCM's receive thread, made by lcm.LCM below, inherits the policy.
try:
    os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(85))
except (PermissionError, OSError):
    print("note: SCHED_FIFO not permitted; the listener's receive times may lag")
lc = lcm.LCM(URL)


def on(ch, data):
    t = time.monotonic()
    msg = {CH.STATE: joint_state_t, CH.COMMAND: joint_torque_t, CH.STATUS: controller_status_t}[ch].decode(data)
    with lock:
        events.append((t, ch, msg))


for ch in (CH.STATE, CH.COMMAND, CH.STATUS):
    lc.subscribe(ch, on)
running = True


def pump():
    while running:
        lc.handle_timeout(20)


threading.Thread(target=pump, daemon=True).start()


RESUME_JUMP_REL = 1e-6


def first_state_after(mark, proc, poll_s):
    """When the listener first heard HDRAC_STATE after event `mark` (None when proc ended or 30 s passed)."""
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline and proc.poll() is None:
        time.sleep(poll_s)
        with lock:
            t = next((t for t, ch, m in events[mark:] if ch == CH.STATE), None)
        if t is not None:
            return t
    return None


ctl = subprocess.Popen([os.path.join(BIN, "hdrac-controller"), *common])
time.sleep(0.3)
plant = subprocess.Popen([os.path.join(BIN, "hdrac-plant"), *common])
time.sleep(1.5)
plant.send_signal(signal.SIGTERM)
plant.wait(timeout=10)
t_stop = time.monotonic()
time.sleep(0.5)
with lock:
    mark = len(events)
plant2 = subprocess.Popen([os.path.join(BIN, "hdrac-plant"), *common])
# The new plant runs 1 s from its first state (its start-up, at normal priority until it has loaded the
# model, took over 1 s on a busy machine).
t_restart = first_state_after(mark, plant2, 0.01)
check(t_restart is not None, "the new plant published a state")
t_restart = t_restart or time.monotonic()
time.sleep(max(0.0, t_restart + 1.0 - time.monotonic()))
t_end = time.monotonic()
plant2.send_signal(signal.SIGTERM)
plant2.wait(timeout=10)
time.sleep(0.5)
# Phase 3: the controller held while the third plant starts.
with lock:
    mark3 = len(events)
ctl.send_signal(signal.SIGSTOP)
plant3 = subprocess.Popen([os.path.join(BIN, "hdrac-plant"), *common])
t3 = first_state_after(mark3, plant3, 0.002)
time.sleep(0.03)
ctl.send_signal(signal.SIGCONT)
t_cont = time.monotonic()
time.sleep(1.0)
t3_end = time.monotonic()
plant3.send_signal(signal.SIGTERM)
plant3.wait(timeout=10)
ctl.send_signal(signal.SIGTERM)
rc = ctl.wait(timeout=10)
running = False
time.sleep(0.05)

with lock:
    ev = list(events)
before = ev[:mark]
# The watchdog counts from the last state the controller used, i.e. answered. That is normally the plant's
# last state; but when a stall of the machine stops both daemons for 3 periods, the controller discards the
# states of one watchdog interval after it (its guard against answering a backlog, see docs/reliability.md),
# and a plant stopped right after such a stall leaves a last state or two that were never used.
answered = {m.state_seq for t, ch, m in before if ch == CH.COMMAND}
last_seq = max(m.seq for t, ch, m in before if ch == CH.STATE and m.seq in answered)
unused_tail = sum(1 for t, ch, m in before if ch == CH.STATE and m.seq > last_seq)
if unused_tail:
    print(f"note: the plant's last {unused_tail} state(s) were not answered (a stall before it stopped)")
last_state = max(t for t, ch, m in before if ch == CH.STATE and m.seq == last_seq)
# (a loaded machine may delay the plant by 3 periods mid-run too: that is the watchdog doing its job; the
# fault this test provokes is the first one after the last state used)
faults = [(t, m) for t, ch, m in before
          if ch == CH.STATUS and t > last_state and m.faults & controller_status_t.FAULT_STALE_STATE]
cmds_after_fault = [t for t, ch, m in before if ch == CH.COMMAND and faults and t > faults[0][0]]
check(len(faults) > 0, "a FAULT_STALE_STATE status after the plant stopped")
if faults:
    delay = faults[0][0] - last_state
    print(f"fault {delay * 1e3:.2f} ms after the last state answered (watchdog 3 periods = {3 * PERIOD * 1e3:.0f} ms)")
    # 3 periods of silence, then the next tick: at most 4 periods plus the scheduler's lateness on this
    # shared VM (p99 ~0.15 ms, max ~3 ms: docs/benchmarks.md) and the listener's own receive delay
    window = (last_state, faults[0][0])
    check(delay <= 4 * PERIOD + 0.010, f"the fault comes within 3 periods (+1 tick +10 ms of scheduling slack): "
          f"{delay * 1e3:.2f} ms", bound=bound((4 * PERIOD + 0.010) * 1e3, delay * 1e3, window))
    early = delay < 3 * PERIOD - 0.0005
    # (an early fault is a watchdog bug, or the listener hearing the last state late)
    check(not early, f"and not before 3 periods of silence: {delay * 1e3:.2f} ms",
          bound=bound((3 * PERIOD - 0.0005) * 1e3, delay * 1e3, window))
    if early or delay > 4 * PERIOD + 0.010:  # what the listener heard around it
        tf = faults[0][0]
        for t, ch, m in before:
            if tf - 0.008 < t < tf + 0.002:
                what = {CH.STATE: lambda m: f"seq {m.seq} flags {m.flags} utime {m.utime}",
                        CH.COMMAND: lambda m: f"state_seq {m.state_seq}",
                        CH.STATUS: lambda m: f"state_seq {m.state_seq} faults {m.faults}"}[ch](m)
                print(f"  {(t - tf) * 1e3:8.3f} ms  {ch:14s} {what}")
check(not cmds_after_fault, f"no command after the fault ({len(cmds_after_fault)} seen)")

after = ev[mark:]
cmds2 = [m for t, ch, m in after if ch == CH.COMMAND and t <= t_end]
stat2 = [m for t, ch, m in after if ch == CH.STATUS and t <= t_end]
# the new plant starts and publishes within the second; a stall of the machine takes periods from it
check(len(cmds2) > 800, f"control resumed with the new plant ({len(cmds2)} commands in 1 s, > 800)",
      bound=bound(200 * PERIOD * 1e3, (1000 - len(cmds2)) * PERIOD * 1e3, (t_restart, t_end)))
check(any(s.faults == 0 for s in stat2[-100:]), "the fault cleared after the resume")
first_run = next(m for t, ch, m in before if ch == CH.COMMAND)
if cmds2:
    print(f"first command of the run (seq {first_run.state_seq}) {list(first_run.torque)}; "
          f"first after resume (seq {cmds2[0].state_seq}) {list(cmds2[0].torque)}")
    if cmds2[0].state_seq == first_run.state_seq:
        check(list(cmds2[0].torque) == list(first_run.torque),
              "the first command after the resume equals the run's first command (same start state): no torque jump")
    else:
        # A stall of the machine took the new plant's first states from the controller, which answers the
        # newest: a later state of a plant held by its brake since the start, a few periods of creep from the
        # first (3e-11 relative, measured); a jump (the old plant's motion continued) is of order 1
        scale = max(abs(x) for x in first_run.torque)
        diff = max(abs(a - b) for a, b in zip(cmds2[0].torque, first_run.torque))
        check(diff <= RESUME_JUMP_REL * scale,
              f"the first command after the resume (seq {cmds2[0].state_seq}, not {first_run.state_seq}: the machine "
              f"took the first states) is within {RESUME_JUMP_REL:g} of the run's first command relative to its "
              f"largest torque: {diff / scale:.3g}")
check(t3 is not None, "the third plant published a state while the controller was held")
third = ev[mark3:]
states3 = [m for t, ch, m in third if ch == CH.STATE and t <= t3_end]
cmds3 = [m for t, ch, m in third if ch == CH.COMMAND and t_cont <= t <= t3_end]
stat3 = [m for t, ch, m in third if ch == CH.STATUS and t_cont <= t <= t3_end]
keys3 = {(m.seq, m.utime) for m in states3}
print(f"third plant: {len(states3)} states, {len(cmds3)} commands in the second after SIGCONT, "
      f"first answered seq {cmds3[0].state_seq if cmds3 else None}")
check(all((c.state_seq, c.utime) in keys3 for c in cmds3),
      "every command after SIGCONT answers a state of the third plant (its seq and utime)")
check(len(cmds3) > 800, f"control resumed after the held restart ({len(cmds3)} commands in 1 s, > 800)",
      bound=bound(200 * PERIOD * 1e3, (1000 - len(cmds3)) * PERIOD * 1e3, (t_cont, t3_end)))
check(any(s.faults == 0 for s in stat3[-100:]), "the fault cleared after the held restart")
check(rc == 0, "the controller exits 0 on SIGTERM")
finish()
