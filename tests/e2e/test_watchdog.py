"""The controller's watchdog, real time at 1 kHz: stop the plant (SIGTERM) mid-run and check the fault and
that commands stop; start a new plant and check that control resumes, and that the first command after
the resume is bit-identical to the first command of the run (same start state: no hidden state, no jump)."""
import os
import signal
import subprocess
import threading
import time

import lcm

from e2e import BIN, ROOT, URL, check, finish
from hdrac import controller_status_t, joint_state_t, joint_torque_t

PERIOD = 0.001
cfg = os.path.join(ROOT, "scenarios", "example2.yaml")
common = ["--config", cfg, "--realtime", "--lcm-url", URL, "--set", f"controller.period={PERIOD}"]

events = []  # (recv monotonic s, channel, decoded)
lock = threading.Lock()
lc = lcm.LCM(URL)


def on(ch, data):
    t = time.monotonic()
    msg = {"HDRAC_STATE": joint_state_t, "HDRAC_COMMAND": joint_torque_t, "HDRAC_STATUS": controller_status_t}[ch].decode(data)
    with lock:
        events.append((t, ch, msg))


for ch in ("HDRAC_STATE", "HDRAC_COMMAND", "HDRAC_STATUS"):
    lc.subscribe(ch, on)
running = True


def pump():
    while running:
        lc.handle_timeout(20)


threading.Thread(target=pump, daemon=True).start()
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
time.sleep(1.0)
plant2.send_signal(signal.SIGTERM)
plant2.wait(timeout=10)
ctl.send_signal(signal.SIGTERM)
rc = ctl.wait(timeout=10)
running = False
time.sleep(0.05)

with lock:
    ev = list(events)
before = ev[:mark]
last_state = max(t for t, ch, m in before if ch == "HDRAC_STATE")
# (a loaded machine may delay the plant by 3 periods mid-run too: that is the watchdog doing its job; the
# fault this test provokes is the first one after the last state)
faults = [(t, m) for t, ch, m in before
          if ch == "HDRAC_STATUS" and t > last_state and m.faults & controller_status_t.FAULT_STALE_STATE]
cmds_after_fault = [t for t, ch, m in before if ch == "HDRAC_COMMAND" and faults and t > faults[0][0]]
check(len(faults) > 0, "a FAULT_STALE_STATE status after the plant stopped")
if faults:
    delay = faults[0][0] - last_state
    print(f"fault {delay * 1e3:.2f} ms after the last state (watchdog 3 periods = {3 * PERIOD * 1e3:.0f} ms)")
    # 3 periods of silence, then the next tick: at most 4 periods plus the scheduler's lateness on this
    # shared VM (p99 ~0.35 ms, max ~3 ms, TOOLCHAIN.md) and the listener's own receive delay
    check(delay <= 4 * PERIOD + 0.010, "the fault comes within 3 periods (+1 tick +10 ms of scheduling slack)")
    check(delay >= 3 * PERIOD - 0.0005, "and not before 3 periods of silence")
check(not cmds_after_fault, f"no command after the fault ({len(cmds_after_fault)} seen)")

after = ev[mark:]
cmds2 = [m for t, ch, m in after if ch == "HDRAC_COMMAND"]
stat2 = [m for t, ch, m in after if ch == "HDRAC_STATUS"]
check(len(cmds2) > 800, f"control resumed with the new plant ({len(cmds2)} commands in 1 s)")
check(any(s.faults == 0 for s in stat2[-100:]), "the fault cleared after the resume")
first_run = next(m for t, ch, m in before if ch == "HDRAC_COMMAND")
if cmds2:
    same = cmds2[0].state_seq == first_run.state_seq and list(cmds2[0].torque) == list(first_run.torque)
    print(f"first command of the run (seq {first_run.state_seq}) {list(first_run.torque)}; "
          f"first after resume (seq {cmds2[0].state_seq}) {list(cmds2[0].torque)}")
    check(same, "the first command after the resume equals the run's first command (same start state): no torque jump")
check(rc == 0, "the controller exits 0 on SIGTERM")
finish()
