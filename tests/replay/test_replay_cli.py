"""hdrac-replay against doctored copies of a golden log: one altered byte inside a logged torque makes it
fail and name that very message; a log with no controller configuration is a clear error; a log cut so it
starts mid-run replays what it can; a log with two configurations applies both; with the sampling interval
measured, a log that lost a state or a command the controller answered still replays bit for bit."""
import os
import struct
import subprocess
import sys

import lcm

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "e2e"))
from e2e import BUILD, ROOT, check, finish  # noqa: E402  (also puts the generated types on the path)
from hdrac import config_t, controller_status_t, joint_state_t, joint_torque_t  # noqa: E402
from hdrac_tools import channels as CH  # noqa: E402

REPLAY = os.path.join(BUILD, "bin", "hdrac-replay")
GOLDEN = os.path.join(ROOT, "tests", "data", "example2-hdrac.lcmlog")
OUT = os.path.join(BUILD, "test-output", "replay_cli")
os.makedirs(OUT, exist_ok=True)


def rewrite(dst, transform):
    """Copies GOLDEN to dst through transform(index, event) -> list of (channel, data)."""
    src, out = lcm.EventLog(GOLDEN, "r"), lcm.EventLog(dst, "w", overwrite=True)
    for i, ev in enumerate(src):
        for ch, data in transform(i, ev):
            out.write_event(ev.timestamp, ch, data)
    out.close()


def run(log):
    r = subprocess.run([REPLAY, log], capture_output=True, text=True, timeout=120)
    return r.returncode, r.stdout + r.stderr


rc, text = run(GOLDEN)
check(rc == 0, f"the golden log replays: {text.strip()}")

# one altered byte: the last byte of joint 3's torque of the 40th command
events = list(lcm.EventLog(GOLDEN, "r"))
cmd_events = [i for i, ev in enumerate(events) if ev.channel == CH.COMMAND]
target_event, target_index = cmd_events[40], 40
msg = joint_torque_t.decode(events[target_event].data)
# payload: 8-byte fingerprint, utime, state_seq (int64), num_joints (int32), then the doubles
offset = 8 + 8 + 8 + 4 + 2 * 8 + 7


def flip(i, ev):
    data = bytearray(ev.data)
    if i == target_event:
        data[offset] ^= 0x01
    return [(ev.channel, bytes(data))]


altered = os.path.join(OUT, "altered.lcmlog")
rewrite(altered, flip)
logged = struct.unpack(">d", bytearray(events[target_event].data)[offset - 7:offset + 1])[0]
rc, text = run(altered)
print(text.strip())
check(rc == 1, "an altered byte makes the replay fail (exit 1)")
check(f"command #{target_index} " in text and f"state_seq {msg.state_seq}" in text and "joint 3" in text,
      f"it names the first differing message: command #{target_index}, state_seq {msg.state_seq}, joint 3")
check(f"{len(cmd_events) - 1} bit-identical" in text or f"{len(cmd_events) - 2} bit-identical" in text,
      "every other command still compares bit-identical")

# no controller configuration at all
noconf = os.path.join(OUT, "noconfig.lcmlog")
rewrite(noconf, lambda i, ev: [] if ev.channel == CH.CONFIG else [(ev.channel, ev.data)])
rc, text = run(noconf)
check(rc == 2 and "no controller configuration" in text and text.count("\n") == 1,
      f"a log without a configuration is a one-line error, exit 2: {text.strip()}")

# a log that starts mid-run: drop the first 100 events, configuration included; re-add the configuration
# 150 events later, as the controller's once-a-second republication would
conf = [ev for ev in events if ev.channel == CH.CONFIG][-1]  # the last: it has the hold posture
mid = os.path.join(OUT, "midrun.lcmlog")
rewrite(mid, lambda i, ev: [] if i < 100 else ([(ev.channel, ev.data)] + ([(CH.CONFIG, conf.data)] if i == 150 else [])))
rc, text = run(mid)
print(text.strip())
check(rc == 0 and "before a configuration" in text, "a log starting mid-run replays from its first configuration on")

# two configurations: a second, different controller configuration halfway (another target) must be
# applied: the commands after it were computed with it, so the replay of the golden with it inserted
# differs right there
other = config_t.decode(conf.data)
other.text = other.text.replace('"position": [-0.05, 0.05, 0.8]', '"position": [-0.05, 0.06, 0.8]')
assert other.text != config_t.decode(conf.data).text
two = os.path.join(OUT, "twoconfigs.lcmlog")
half = cmd_events[len(cmd_events) // 2]
rewrite(two, lambda i, ev: [(CH.CONFIG, other.encode())] + [(ev.channel, ev.data)] if i == half else [(ev.channel, ev.data)])
rc, text = run(two)
idx = len(cmd_events) // 2
print(text.strip())
check(rc == 1 and f"first difference: command #{idx} " in text,
      f"a second configuration is applied from where it appears (first difference at command #{idx})")

# a command the logger received before its state (a multicast send reaches the subscribers one after another,
# and the controller can answer in between): the 100th command swapped with the state it answers, which
# precedes it; the replay waits for the state and compares it all the same
import json  # noqa: E402
st_events = {joint_state_t.decode(ev.data).seq: i for i, ev in enumerate(events) if ev.channel == CH.STATE}
c100 = cmd_events[100]
s100 = st_events[joint_torque_t.decode(events[c100].data).state_seq]
order = list(range(len(events)))
order.remove(c100)
order.insert(order.index(s100), c100)
early = os.path.join(OUT, "command-before-state.lcmlog")
out = lcm.EventLog(early, "w", overwrite=True)
for i in order:
    out.write_event(events[i].timestamp, events[i].channel, events[i].data)
out.close()
r = subprocess.run([REPLAY, early, "--json"], capture_output=True, text=True, timeout=120)
res = json.loads(r.stdout) if r.stdout.strip().startswith("{") else {}
full = json.loads(subprocess.run([REPLAY, GOLDEN, "--json"], capture_output=True, text=True, timeout=120).stdout)
check(r.returncode == 0 and res.get("compared") == full["compared"] and res.get("skipped_no_state") == 0,
      f"a command logged before its state is compared once the state comes ({res})")

# controller.sample_interval measured: the law's dt is the plant's periods since the state the previous tick
# answered. The golden's controller answered every state, so its configuration with `measured` replays the
# same commands. A log that lost an answered state, or a command, must not make the replay take the gap for
# a longer hold: the commands (and the status after each tick) say which states the controller answered.
def with_measured(ev):
    if ev.channel != CH.CONFIG:
        return ev.data
    c = config_t.decode(ev.data)
    if c.source != "controller":
        return ev.data
    j = json.loads(c.text)
    j["controller"]["sample_interval"] = "measured"
    c.text = json.dumps(j)
    return c.encode()


def replay_json(log):
    r = subprocess.run([REPLAY, log, "--json"], capture_output=True, text=True, timeout=120)
    return r.returncode, (json.loads(r.stdout.splitlines()[0]) if r.stdout.strip().startswith("{") else {})


def status_for(command_data):
    """The status the controller publishes after a tick, reduced to what the replay reads of it: the state the
    tick answered."""
    st = controller_status_t()
    st.state_seq = joint_torque_t.decode(command_data).state_seq
    st.num_joints = 6
    st.qdd_command, st.torque_command = [0.0] * 6, [0.0] * 6
    return st.encode()


cut_state = st_events[joint_torque_t.decode(events[cmd_events[120]].data).state_seq]
cut_command = cmd_events[90]
cases = (("nothing", None, False, 0), ("the state of command #120", cut_state, False, 0),
         ("command #90, its status logged", cut_command, True, 0),
         ("command #90 and every status (a gap the log cannot tell from a state the controller skipped)",
          cut_command, False, 1))
for k, (name, cut, statuses, rc_want) in enumerate(cases):
    log = os.path.join(OUT, f"measured-{k}.lcmlog")
    rewrite(log, lambda i, ev: ([] if i == cut else [(ev.channel, with_measured(ev))]) +
            ([(CH.STATUS, status_for(ev.data))] if statuses and ev.channel == CH.COMMAND else []))
    rc, res = replay_json(log)
    want = full["compared"] - (cut is not None)
    if rc_want:
        check(rc == 1 and res.get("compared") == want and res.get("identical") == want - 1,
              f"sample_interval measured, the log lacks {name}: the next command differs ({res})")
        continue
    check(rc == 0 and res.get("compared") == want and res.get("identical") == want and
          res.get("skipped_no_state") == (cut == cut_state),
          f"sample_interval measured, the log lacks {name}: {want} commands bit for bit ({res})")

finish()
