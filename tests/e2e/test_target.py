"""A run-time target: a real-time run of example 4 (target: the singular point (0, 0.1501, 0.8)); after 1.5 s
`tools/hdrac target --step` sends (0, 0.25, 0.8) and then a target 500 m away (the tool itself refuses a non-unit
quaternion). The log must hold both targets, the status must switch to the valid one within a few periods of
its arrival, count the far one as rejected and never use it, the wrist centre must end within 1 mm of the
valid one, and the log must replay bit for bit."""
import math
import os
import subprocess
import time

import lcm

from e2e import HDRAC, ROOT, URL, bound, check, delivered, finish, log_metrics, mono_of_wall_us, replay, workdir
from hdrac_tools import logread
from hdrac_tools import channels as CH

d = workdir("target")
log = f"{d}/example4-target.lcmlog"
heard = []
lc = lcm.LCM(URL)
lc.subscribe(CH.STATUS, lambda ch, data: heard.append(time.monotonic()))
run = subprocess.Popen([HDRAC, "launch", os.path.join(ROOT, "scenarios", "example4.yaml"), "--realtime",
                        "--duration", "4", "--log", log, "--lcm-url", URL, "-q"],
                       stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
# The targets go out 1.5 s into the run (the arm is settling): counted from the controller's first status,
# since the launcher's start (logger, controller, plant: ~0.5 s) takes longer on a busy machine, and a target
# sent before the controller and the logger listen is lost.
end = time.monotonic() + 60
while not heard and time.monotonic() < end and run.poll() is None:
    lc.handle_timeout(50)
check(bool(heard), "the controller's status is heard (the run started)")
if heard:
    time.sleep(max(0.0, heard[0] + 1.5 - time.monotonic()))
new = (0.0, 0.25, 0.8)


def target(*args):
    return subprocess.run([HDRAC, "target", "--step", *args, "--lcm-url", URL], capture_output=True, text=True,
                          timeout=30)


r = target(*map(str, new))
check(r.returncode == 0, f"hdrac target exits 0 ({r.stdout.strip()}{r.stderr.strip()})")
r = target("0", "0.2", "0.8", "--orientation", "1", "0", "0", "0.1")
check(r.returncode == 2 and "unit quaternion" in r.stderr, f"a non-unit quaternion is refused by the tool ({r.stderr.strip()})")
r = target("500", "0", "0")
check(r.returncode == 0, "a target 500 m away is sent (the controller must reject it)")
out, err = run.communicate(timeout=60)
check(run.returncode == 0, f"launch exits 0 ({err.strip()[-300:]})")

lg = logread.read_log(log, None)
tg = lg.target
check(len(tg.get("utime", ())) == 2, f"the log holds both targets that were sent ({len(tg.get('utime', ()))})")
st = lg.status
tp = st["target_position"]
switched = [i for i in range(len(tp)) if math.dist(tp[i], new) < 1e-12]
check(len(switched) > 0, "the status reports the new target")
if switched:
    # the first status with the new target comes within 3 periods of the target's arrival in the log
    t_target = int(tg["recv"][0]) if "recv" in tg else None
    t_switch = int(st["recv"][switched[0]]) if "recv" in st else None
    if t_target is not None and t_switch is not None:
        late_ms = (t_switch - t_target) / 1e3
        check(t_switch >= t_target, f"the controller used the target after it arrived ({late_ms:.1f} ms)")
        check(late_ms <= (3 * 3000 + 10000) / 1e3,
              f"the controller used the target {late_ms:.1f} ms after it arrived (<= 3 periods + 10 ms)",
              bound=bound((3 * 3000 + 10000) / 1e3, late_ms, (mono_of_wall_us(t_target), mono_of_wall_us(t_switch))))
    far = [i for i in range(switched[0], len(tp)) if math.dist(tp[i], new) > 1e-12]
    check(not far, f"the far-away target never became the target ({len(far)} statuses)")
rej = st["rejected"]
check(int(rej[-1]) - int(rej[0]) >= 1, f"the far-away target is counted as rejected ({int(rej[0])} -> {int(rej[-1])})")
m = log_metrics(log)
dist = math.dist(m["final_wrist_center_m"], new)
# the periods after the switch, as the plant's clock counts them, and the ones the controller answered
judged = True
if switched and "recv" in st:
    t0_us, t1_us = int(st["utime"][switched[0]]), int(lg.state["utime"][-1])
    answered = int(sum(1 for u in lg.command["utime"] if u > t0_us))
    judged = delivered(answered, (t1_us - t0_us) / 3000.0, 3.0, (mono_of_wall_us(t0_us), mono_of_wall_us(t1_us)),
                       "after the switch")
if judged:
    check(dist < 1e-3, f"the wrist centre ends within 1 mm of the new target ({dist * 1e3:.3f} mm)")
rc, o, text = replay(log)
check(rc == 0, f"the log, target included, replays bit for bit ({text.strip()[:160]})")
finish()
