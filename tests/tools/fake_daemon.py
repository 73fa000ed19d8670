"""A stand-in for hdrac-plant or hdrac-controller in the launcher's tests: the daemons' command line, their
LCM traffic in miniature (lockstep: one state per command; real time: a state per period of wall time),
and a record of what happened to it, written to $FAKE_RECORD_DIR/<role>.json.

    fake_daemon.py plant|controller --config S.yaml [--set k=v]... [--lockstep|--realtime] --lcm-url URL
                                   [--channel-prefix P] [--duration S] [--print-config]
The plant ends the run itself at --duration as hdrac-plant does (lockstep: once the state at utime S is
answered; real time: S wall seconds after its first state); --print-config prints the scenario, overrides
applied, as JSON.
Behaviour by environment (ROLE is PLANT or CONTROLLER):
    FAKE_ROLE_DIE_AT=S   exit with status 3 once simulation time reaches S seconds
    FAKE_ROLE_SILENT=1   publish nothing
    FAKE_CONTROLLER_TICK_S=S  the controller's time per state (default 1 ms: a message rate lcm-logger
                              keeps up with on a busy machine)
"""
import json
import os
import signal
import sys
import time

import yaml

sys.path.insert(0, os.path.join(os.environ["HDRAC_BUILD_DIR"], "lcmtypes"))
sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))), "tools"))
import lcm  # noqa: E402
from hdrac import config_t, controller_status_t, joint_state_t, joint_torque_t  # noqa: E402
from hdrac_tools import channels as CH  # noqa: E402

FLAG_RESEND = joint_state_t.FLAG_RESEND
RESEND_S = 0.2


def parse(argv):
    role = argv[0]
    opts = {"sets": [], "realtime": False, "prefix": "", "url": None, "config": None, "duration": 0.0,
            "print_config": False}
    i = 1
    while i < len(argv):
        a = argv[i]
        if a == "--config":
            opts["config"] = argv[i + 1]
            i += 1
        elif a == "--set":
            opts["sets"].append(argv[i + 1])
            i += 1
        elif a == "--realtime":
            opts["realtime"] = True
        elif a == "--lockstep":
            opts["realtime"] = False
        elif a == "--lcm-url":
            opts["url"] = argv[i + 1]
            i += 1
        elif a == "--channel-prefix":
            opts["prefix"] = argv[i + 1]
            i += 1
        elif a == "--duration":
            opts["duration"] = float(argv[i + 1])
            i += 1
        elif a == "--print-config":
            opts["print_config"] = True
        else:
            sys.exit(f"fake {role}: unknown argument {a}")
        i += 1
    return role, opts


def main():
    role, opts = parse(sys.argv[1:])
    env = role.upper()
    die_at = os.environ.get(f"FAKE_{env}_DIE_AT")
    die_at = float(die_at) if die_at else None
    silent = os.environ.get(f"FAKE_{env}_SILENT") == "1"
    tick_s = float(os.environ.get("FAKE_CONTROLLER_TICK_S", "0.001"))
    record = {"role": role, "argv": sys.argv[1:], "pid": os.getpid(), "start": time.time(), "events": []}
    record_path = os.path.join(os.environ["FAKE_RECORD_DIR"], f"{role}.json")

    def save():
        with open(record_path + ".tmp", "w") as f:
            json.dump(record, f)
        os.replace(record_path + ".tmp", record_path)

    with open(opts["config"]) as f:
        scenario = yaml.safe_load(f)
    for s in opts["sets"]:
        k, v = s.split("=", 1)
        node = scenario
        *path, last = k.split(".")
        for key in path:
            node = node.setdefault(key, {})
        node[last] = yaml.safe_load(v)
    scenario.setdefault("controller", {}).setdefault("period", 0.003)
    scenario.setdefault("duration", 3.0)
    if opts["print_config"]:
        print(json.dumps(scenario))
        return 0
    period = float(scenario["controller"]["period"])
    period_us = int(round(period * 1e6))
    last_k = int(round(opts["duration"] / period)) if opts["duration"] > 0 else None

    stop = {"sig": None}

    def on_signal(signum, _frame):
        stop["sig"] = signum

    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)

    lc = lcm.LCM(opts["url"])
    p = opts["prefix"]
    state = {"seq": 0, "utime": 0, "answered": True, "sent_at": 0.0, "last_config_s": -1.0}

    def config(utime):
        c = config_t()
        c.utime = utime
        c.source = role
        c.text = json.dumps({"name": scenario.get("name"), "fake": True,
                             "controller": {"scheme": "fake", "period": period}})
        lc.publish(p + CH.CONFIG, c.encode())

    def die_if_due(utime):
        if die_at is not None and utime >= die_at * 1e6:
            record["events"].append({"what": "die", "t": time.time(), "utime": utime})
            save()
            os._exit(3)

    def publish_state(flags=0):
        s = joint_state_t()
        s.utime = state["utime"]
        s.seq = state["seq"]
        s.num_joints = 6
        s.position = [0.0] * 6
        s.velocity = [0.0] * 6
        s.torque_applied = [0.0] * 6
        s.flags = flags
        lc.publish(p + CH.STATE, s.encode())
        state["sent_at"] = time.monotonic()

    def done():
        record["events"].append({"what": "done", "t": time.time(), "seq": state["seq"]})
        save()
        sys.exit(0)

    if role == "plant":
        def on_command(_ch, data):
            m = joint_torque_t.decode(data)
            if not opts["realtime"] and m.state_seq == state["seq"]:
                state["answered"] = True
                if last_k is not None and state["seq"] >= last_k:
                    done()
        lc.subscribe(p + CH.COMMAND, on_command)
    else:
        def on_state(_ch, data):
            m = joint_state_t.decode(data)
            die_if_due(m.utime)
            if m.utime * 1e-6 - state["last_config_s"] >= 1.0 or state["last_config_s"] < 0:
                config(m.utime)
                state["last_config_s"] = m.utime * 1e-6
            time.sleep(tick_s)
            c = joint_torque_t()
            c.utime, c.state_seq, c.num_joints, c.torque, c.flags = m.utime, m.seq, 6, [0.0] * 6, 0
            lc.publish(p + CH.COMMAND, c.encode())
            st = controller_status_t()
            st.utime, st.state_seq = m.utime, m.seq
            st.scheme, st.variant, st.damping, st.task = "fake", "dddlsm", "rho2", "position"
            st.ee_orientation = st.target_orientation = [1.0, 0.0, 0.0, 0.0]
            lc.publish(p + CH.STATUS, st.encode())
        if not silent:
            lc.subscribe(p + CH.STATE, on_state)

    if not silent:
        config(0)
    t_start = time.monotonic()
    if role == "plant" and not silent:
        if opts["realtime"]:
            state["utime"] = int(time.time() * 1e6)
        publish_state()
        state["answered"] = False
    while stop["sig"] is None:
        try:
            lc.handle_timeout(2)
        except OSError:  # EINTR: a signal arrived
            continue
        if role != "plant" or silent:
            continue
        now = time.monotonic()
        if opts["realtime"]:
            if now - state["sent_at"] >= period:
                state["seq"] += 1
                state["utime"] = int(time.time() * 1e6)
                publish_state()
                if opts["duration"] > 0 and now - t_start >= opts["duration"]:
                    done()  # after a state, as hdrac-plant: the last one is at the duration or later
        elif state["answered"]:
            state["seq"] += 1
            state["utime"] += period_us
            die_if_due(state["utime"])
            publish_state()
            state["answered"] = False
        elif now - state["sent_at"] >= RESEND_S:
            publish_state(FLAG_RESEND)
            record["events"].append({"what": "resend", "t": time.time(), "seq": state["seq"]})
    record["events"].append({"what": "signal", "sig": stop["sig"], "t": time.time(),
                             "ran_s": time.monotonic() - t_start})
    save()
    return 0


if __name__ == "__main__":
    sys.exit(main())
