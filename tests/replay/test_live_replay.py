"""Live replay with LCM's own lcm-logplayer: a plant-less controller (hdrac-controller --replay) answers the
states that lcm-logplayer plays from a golden log, taking its configuration from the played HDRAC_CONFIG;
its commands must match the logged ones bit for bit. Then the same for a fresh log of the 7-joint Panda, whose
configuration the controller learns its joint count from."""
import os
import subprocess
import sys
import threading
import time

import lcm

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "e2e"))
from e2e import BUILD, ROOT, URL, check, finish, launch, workdir  # noqa: E402  (also puts the generated types on the path)
from hdrac import joint_torque_t  # noqa: E402
from hdrac_tools import channels as CH  # noqa: E402

SITE = os.path.dirname(os.path.dirname(lcm.__file__))


def live_replay(name, golden):
    logged = {}
    for ev in lcm.EventLog(golden, "r"):
        if ev.channel == CH.COMMAND:
            m = joint_torque_t.decode(ev.data)
            logged[m.state_seq] = ev.data
    got = {}
    lc = lcm.LCM(URL)
    lc.subscribe(CH.COMMAND, lambda ch, data: got.setdefault(joint_torque_t.decode(data).state_seq, data))
    stop = False

    def pump():
        while not stop:
            lc.handle_timeout(20)

    th = threading.Thread(target=pump, daemon=True)
    th.start()
    ctl = subprocess.Popen([os.path.join(BUILD, "bin", "hdrac-controller"), "--replay", "--lcm-url", URL])
    time.sleep(0.5)
    play = subprocess.run([os.path.join(SITE, "bin", "lcm-logplayer"), "-s", "0.5", "-e", "^HDRAC_(STATE|CONFIG)$",
                           "-l", URL, golden], capture_output=True, text=True, timeout=120)
    time.sleep(0.5)
    ctl.terminate()
    rc = ctl.wait(timeout=10)
    stop = True
    th.join()
    same = sum(1 for s, d in logged.items() if got.get(s) == d)
    print(f"{name}: {len(logged)} logged commands, {len(got)} answered live, {same} byte-identical")
    check(play.returncode == 0, f"{name}: lcm-logplayer played the log")
    check(rc == 0, f"{name}: the replaying controller exits 0 on SIGTERM")
    check(len(logged) > 100 and same == len(logged), f"{name}: every logged command is reproduced byte for byte live")
    check(set(got) <= set(logged), f"{name}: no command for a state that is not in the log")


for name in ("example2-darac", "example3-hdrac-pose"):
    golden = os.path.join(ROOT, "tests", "data", name + ".lcmlog")
    check(os.path.exists(golden), f"{name}: the golden log is there")
    if os.path.exists(golden):
        live_replay(name, golden)
panda = os.path.join(workdir("live_replay"), "panda-selfmotion.lcmlog")
check(launch("panda-selfmotion.yaml", panda, "--duration", "1") == 0, "panda-selfmotion: launch exits 0")
live_replay("panda-selfmotion", panda)
finish()
