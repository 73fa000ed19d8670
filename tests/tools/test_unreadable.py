"""Every log tool (metrics, plot, plot --max-points, view, view --stream, export) on a log holding what it
cannot read: payloads no type decodes (garbage, and states and commands with their fingerprint but too few
bytes for their fields), events on channels no hdrac type names, and a last event cut short. Each reads to
the last whole event, does its work, and names every kind with its count on one line of stderr."""
import json
import os
import shutil
import subprocess
import sys
import tempfile
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import synthlog  # noqa: E402
import lcm  # noqa: E402
from mcap.reader import make_reader  # noqa: E402
from hdrac_tools import channels as CH  # noqa: E402

HDRAC = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))), "tools", "hdrac")
EVERY = 97   # one of each unreadable kind after every 97th event of the synthetic run


def run(*args):
    return subprocess.run([HDRAC, *args], capture_output=True, text=True, timeout=300)


class Unreadable(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.dir = tempfile.mkdtemp(prefix="hdrac-unreadable-", dir=os.environ.get("HDRAC_TEST_OUT"))
        clean = synthlog.write(os.path.join(cls.dir, "synth.lcmlog"))
        cls.log = os.path.join(cls.dir, "unreadable.lcmlog")
        out = lcm.EventLog(cls.log, "w", overwrite=True)
        n = k = 0
        last = None
        for i, ev in enumerate(lcm.EventLog(clean, "r")):
            out.write_event(ev.timestamp, ev.channel, ev.data)
            n += 1
            if ev.channel == CH.STATE:
                last = ev.data
            if i % EVERY == 0 and last is not None:
                out.write_event(ev.timestamp, CH.STATE, b"\x13" * 40)           # garbage
                out.write_event(ev.timestamp, CH.STATE, last[:30])              # its fingerprint, too short
                out.write_event(ev.timestamp, CH.COMMAND, last[:8] + b"\x00")   # a state's fingerprint, short
                out.write_event(ev.timestamp, "MYSTERY", b"hello")
                n += 4
                k += 1
        out.write_event(10**12, CH.STATE, last)
        out.close()
        with open(cls.log, "rb") as f:
            whole = f.read()
        cut = 9
        with open(cls.log, "wb") as f:
            f.write(whole[:-cut])
        cls.events, cls.kinds = n, k
        cls.cut = 28 + len(CH.STATE) + len(last) - cut   # the cut event: header, channel, payload
        # the synthetic run's own: one status of another type, one event on OTHER_CHANNEL
        cls.undecodable = {CH.STATE: 2 * k, CH.COMMAND: k, CH.STATUS: 1}
        cls.foreign = {"MYSTERY": k, "OTHER_CHANNEL": 1}

    def assert_named(self, stderr, tool, undecodable, what="undecodable payloads"):
        lines = [ln for ln in stderr.splitlines() if ln.startswith(f"hdrac {tool}: unreadable.lcmlog: ")]
        self.assertEqual(len(lines), 1, stderr)
        line = lines[0]
        self.assertIn(f"{sum(undecodable.values())} {what} ("
                      + ", ".join(f"{c} {n}" for c, n in sorted(undecodable.items())) + ")", line)
        self.assertIn(f"{sum(self.foreign.values())} events on channels no hdrac type names (MYSTERY "
                      f"{self.kinds}, OTHER_CHANNEL 1)", line)
        self.assertIn(f"the last event cut short ({self.cut} bytes", line)

    def test_metrics(self):
        r = run("metrics", self.log)
        self.assertEqual(r.returncode, 0, r.stderr)
        m = json.loads(r.stdout)
        self.assertEqual(m["undecodable"], self.undecodable)
        self.assertEqual(m["truncated_tail_bytes"], self.cut)
        self.assertEqual(m["messages"]["MYSTERY"], self.kinds)
        self.assertEqual(sum(m["messages"].values()), self.events)
        self.assertEqual(m["boundary_touches"], synthlog.EXPECTED["boundary_touches"])
        self.assert_named(r.stderr, "metrics", self.undecodable)

    def test_plot(self):
        for extra in ([], ["--max-points", "50"]):
            out = os.path.join(self.dir, "plots" + "".join(extra))
            r = run("plot", self.log, "-o", out, *extra)
            self.assertEqual(r.returncode, 0, r.stderr)
            pngs = r.stdout.split()
            self.assertGreaterEqual(len(pngs), 5)
            self.assertTrue(all(os.path.getsize(p) > 1000 for p in pngs))
            self.assert_named(r.stderr, "plot", self.undecodable)

    def test_view(self):
        for extra in ([], ["--stream"]):
            out = os.path.join(self.dir, "view" + "".join(extra) + ".html")
            r = run("view", self.log, "-o", out, *extra)
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertGreater(os.path.getsize(out), 10000)
            self.assert_named(r.stderr, "view", self.undecodable)

    def test_export(self):
        out = os.path.join(self.dir, "unreadable.mcap")
        r = run("export", self.log, "-o", out)
        self.assertEqual(r.returncode, 0, r.stderr)
        with open(out, "rb") as f:
            msgs = list(make_reader(f).iter_messages(log_time_order=False))
        self.assertEqual(len(msgs), self.events)
        raw = {}
        for schema, channel, _ in msgs:
            if schema.name == "lcm.raw":
                raw[channel.topic] = raw.get(channel.topic, 0) + 1
        # the short command is raw; the synthetic status of another type decodes as that type
        expect = {CH.STATE: 2 * self.kinds, CH.COMMAND: self.kinds, **self.foreign}
        self.assertEqual(raw, expect)
        self.assert_named(r.stderr, "export", expect, "payloads no hdrac type decodes, kept as lcm.raw")


if __name__ == "__main__":
    if os.environ.get("HDRAC_TEST_OUT"):
        shutil.rmtree(os.environ["HDRAC_TEST_OUT"], ignore_errors=True)
        os.makedirs(os.environ["HDRAC_TEST_OUT"])
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "support"))
    import unittest_main
    unittest_main.main()
