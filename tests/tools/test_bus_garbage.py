"""The Python tools that listen on the bus survive payloads their types cannot decode, and count them by channel
(inside tests/netns-run; no daemons): tools/hdrac view --live, sent another type's payloads, random bytes,
truncated states, statuses and configurations (their own fingerprint, too few bytes: struct.error in the
generated decoder), keeps serving, counts each in /stats under its channel, and still draws the good states
sent after them; the launcher's listener counts them the same way (busrecv.Decoder)."""
import argparse
import json
import os
import random
import re
import subprocess
import sys
import time
import unittest
import urllib.request

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
HDRAC = os.path.join(REPO, "tools", "hdrac")
sys.path.insert(0, os.path.join(os.environ["HDRAC_BUILD_DIR"], "lcmtypes"))
sys.path.insert(0, os.path.join(REPO, "tools"))

import lcm  # noqa: E402
import hdrac as T  # noqa: E402
from hdrac_tools import channels as CH  # noqa: E402
from hdrac_tools.launch import Launch  # noqa: E402

PORT = int(os.environ.get("HDRAC_TEST_PORT", "17811"))
URL = f"udpm://239.255.76.67:{PORT}?ttl=0"
PREFIX = "GARBAGE_"


def state(seq):
    m = T.joint_state_t()
    m.utime, m.seq, m.num_joints = 1000 * seq, seq, 6
    m.position = [0.1 * i for i in range(6)]
    m.velocity = [0.0] * 6
    m.torque_applied = [0.0] * 6
    return m.encode()


def status():
    m = T.controller_status_t()
    m.num_joints = 6
    for field, typename, dims in zip(m.__slots__, m.__typenames__, m.__dimensions__):
        zero = 0.0 if typename in ("double", "float") else 0
        if dims is not None:
            setattr(m, field, [zero] * (dims[0] if isinstance(dims[0], int) else 6))
    return m.encode()


class LiveViewSurvivesGarbage(unittest.TestCase):
    def setUp(self):
        self.server = subprocess.Popen([HDRAC, "view", "--live", "--port", "0", "--lcm-url", URL,
                                        "--channel-prefix", PREFIX, "--robot",
                                        os.path.join(REPO, "robot", "puma560.urdf")],
                                       stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        line = self.server.stdout.readline()
        m = re.search(r"(http://127\.0\.0\.1:\d+/)", line)
        if not m:
            self.server.kill()
            raise AssertionError(f"no URL from the live server: {line!r} {self.server.stderr.read()}")
        self.url = m.group(1)
        self.lc = lcm.LCM(URL)

    def tearDown(self):
        self.server.terminate()
        self.server.wait(20)
        self.server.stdout.close()
        self.server.stderr.close()

    def stats(self):
        with urllib.request.urlopen(self.url + "stats", timeout=10) as r:
            return json.loads(r.read())

    def wait_for(self, what, timeout=20.0):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            s = self.stats()
            if what(s):
                return s
            time.sleep(0.05)
        self.fail(f"timed out; last stats {s}")

    def send(self, name, data):
        self.lc.publish(PREFIX + name, data)

    def test_counts_and_survives(self):
        rnd = random.Random(7)
        good = state(1)
        # wrong fingerprints: another type's payload and random bytes, on each channel the view reads
        foreign = {CH.STATE: status(), CH.STATUS: good, CH.TARGET: good, CH.CONFIG: good}
        for name, data in foreign.items():
            self.send(name, data)
            self.send(name, bytes(rnd.getrandbits(8) for _ in range(rnd.randrange(1, 200))))
        s = self.wait_for(lambda s: sum(s["undecodable"].values()) >= 8)
        self.assertEqual(s["undecodable"], {PREFIX + n: 2 for n in foreign})
        self.assertEqual(s["composed"], 0)
        # the state's own fingerprint, cut short: the composer's decoder raises struct.error on it
        self.send(CH.STATE, good[:20])
        s = self.wait_for(lambda s: s["undecodable"].get(PREFIX + CH.STATE) == 3)
        self.assertEqual(s["composed"], 0)
        # a good state draws a frame; then a truncated status and configuration beside the next good state
        self.send(CH.STATE, good)
        s = self.wait_for(lambda s: s["composed"] == 1)
        self.send(CH.STATUS, status()[:40])
        self.send(CH.CONFIG, T.config_t()._get_packed_fingerprint() + b"\x00\x00")
        time.sleep(0.3)
        self.send(CH.STATE, state(2))
        s = self.wait_for(lambda s: s["composed"] == 2 and s["undecodable"].get(PREFIX + CH.STATUS) == 3)
        self.assertEqual(s["undecodable"][PREFIX + CH.STATE], 3)
        self.assertIsNone(self.server.poll(), "the live view died")
        self.assertIsNone(s["error"])
        self.server.terminate()
        self.assertEqual(self.server.wait(20), 0)
        err = self.server.stderr.read()
        for name in (CH.STATE, CH.STATUS, CH.TARGET):
            self.assertIn(f"an undecodable payload on {PREFIX}{name}", err)
        self.assertIn("undecodable payloads (", err)


class LaunchListenerCounts(unittest.TestCase):
    def test_the_launchers_state_and_config_handlers(self):
        """Launch.on_message, as its bus receive calls it: truncated and foreign states and configurations are
        counted by channel, not raised; a good state still advances the run's clock."""
        launcher = Launch(argparse.Namespace(quiet=True))
        launcher.state_channel, launcher.config_channel = CH.STATE, CH.CONFIG
        launcher.state_type, launcher.config_type = T.joint_state_t, T.config_t
        for data in (state(1)[:20], status(), b"\x01" * 9):
            launcher.on_message(CH.STATE, data)
        launcher.on_message(CH.CONFIG, T.config_t()._get_packed_fingerprint() + b"\x00")
        launcher.on_message(CH.STATE, state(5))
        self.assertEqual(launcher.decoder.undecodable, {CH.STATE: 3, CH.CONFIG: 1})
        self.assertEqual((launcher.states, launcher.last_utime), (1, 5000))
        self.assertEqual(launcher.decoder.summary(), f"4 undecodable payloads ({CH.CONFIG} 1, {CH.STATE} 3)")


if __name__ == "__main__":
    sys.path.insert(0, os.path.join(REPO, "tests", "support"))
    import unittest_main
    unittest_main.main()
