"""tools/hdrac export: the MCAP written a window at a time by libhdrac_jsonrows against the one written a
message at a time in Python (export(by_message=True), the export as it was), message by message: the same
channels, schemas, messages, times and sequences, in the same order, the JSON text byte for byte. On every
golden log, on a generated minute (the synthetic run 15 times back to back), on a log of awkward events
(undecodable payloads, unknown channels, foreign types, strings beyond ASCII or with escapes, counted arrays
whose count does not match, a last event cut short) and on doubles chosen to hit every branch of repr."""
import math
import os
import shutil
import struct
import sys
import tempfile
import unittest

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import synthlog  # noqa: E402
import lcm  # noqa: E402
from mcap.reader import make_reader  # noqa: E402
from hdrac import config_t, controller_status_t, joint_state_t  # noqa: E402
from hdrac_tools import channels as CH, export, jsonrows  # noqa: E402

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DATA = os.path.join(REPO, "tests", "data")


def contents(path):
    """Every message in file order with its channel and schema, and the file's metadata."""
    with open(path, "rb") as f:
        r = make_reader(f)
        msgs = [(ch.id, ch.topic, ch.message_encoding, sch.id, sch.name, sch.encoding, sch.data, m.log_time,
                 m.publish_time, m.sequence, m.data) for sch, ch, m in r.iter_messages(log_time_order=False)]
        meta = [(m.name, m.metadata) for m in r.iter_metadata()]
        stats = r.get_summary().statistics
    return msgs, meta, stats


def state(seq, values):
    m = joint_state_t()
    m.utime, m.seq, m.num_joints = 1000 * seq, seq, 6
    m.position, m.velocity, m.torque_applied = values[:6], values[6:12], values[12:18]
    m.flags = seq
    return m


class SameMessages(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.dir = tempfile.mkdtemp(prefix="hdrac-export-", dir=os.environ.get("HDRAC_TEST_OUT"))

    def assert_same(self, log):
        self.assertTrue(jsonrows.available(), "libhdrac_jsonrows is not built")
        name = os.path.splitext(os.path.basename(log))[0]
        ref, new = (os.path.join(self.dir, f"{name}-{kind}.mcap") for kind in ("by-message", "windows"))
        done_ref = export.export(log, ref, by_message=True)
        done_new = export.export(log, new, by_message=False)
        self.assertEqual(done_ref, done_new)
        counts_ref = done_ref["messages"]
        a, b = contents(ref), contents(new)
        self.assertEqual(len(a[0]), sum(counts_ref.values()))
        self.assertEqual(len(a[0]), len(b[0]), name)
        for k, (x, y) in enumerate(zip(a[0], b[0])):
            if x != y:
                self.fail(f"{name}: message {k} differs:\n{x[:10]} {x[10][:400]!r}\n{y[:10]} {y[10][:400]!r}")
        self.assertEqual(a[1], b[1])
        self.assertEqual((a[2].message_count, a[2].schema_count, a[2].channel_count, a[2].message_start_time,
                          a[2].message_end_time, dict(a[2].channel_message_counts)),
                         (b[2].message_count, b[2].schema_count, b[2].channel_count, b[2].message_start_time,
                          b[2].message_end_time, dict(b[2].channel_message_counts)))
        return a[0]

    def test_goldens(self):
        logs = sorted(n for n in os.listdir(DATA) if n.endswith(".lcmlog"))
        self.assertTrue(logs)
        for n in logs:
            self.assert_same(os.path.join(DATA, n))

    def test_a_generated_minute(self):
        import longlog
        short = synthlog.write(os.path.join(self.dir, "synth.lcmlog"))
        msgs = self.assert_same(longlog.write(short, os.path.join(self.dir, "synth-minute.lcmlog"), 16))
        self.assertGreater(msgs[-1][7] - msgs[0][7], 60e9)   # a minute of log time

    def test_awkward_events(self):
        path = os.path.join(self.dir, "awkward.lcmlog")
        log = lcm.EventLog(path, "w", overwrite=True)
        good = state(1, [0.1 * i for i in range(18)]).encode()
        for k in range(40):
            log.write_event(10 * k, CH.STATE, state(k, [k + 0.25 * i for i in range(18)]).encode())
            if k % 7 == 3:
                log.write_event(10 * k + 1, CH.STATE, good[:8] + bytes(len(good) - 8))        # zeros: decodes
                log.write_event(10 * k + 2, CH.STATE, bytes(range(len(good) % 256)) * 1)      # garbage
                log.write_event(10 * k + 3, CH.STATE, good[:-3])                              # short
                log.write_event(10 * k + 4, "SOMEONE_ELSES", b"\x01\x02\x03")                 # unknown
                log.write_event(10 * k + 5, "SOMEONE_ELSES", good)                            # a state there
                log.write_event(10 * k + 6, CH.STATUS, good)                                  # another type
            if k % 11 == 5:
                wrong = bytearray(good)
                struct.pack_into(">i", wrong, 24, 5)      # num_joints 5 over arrays of 6: decodes otherwise
                log.write_event(10 * k + 7, CH.STATE, bytes(wrong))
        for text in ('{"a": "plain"}', 'quotes " and \\ and \n\t\r\b\f \x01 \x7f', "beyond ASCII: é ∞ \U0001F600",
                     "bad UTF-8 follows"):
            c = config_t()
            c.utime, c.source, c.text = 5, "controller", text
            data = c.encode()
            if text.startswith("bad"):
                data = data[:-2] + b"\xff\x00"   # the text's last byte, before its NUL
            log.write_event(500, CH.CONFIG, data)
        s = controller_status_t()
        s.scheme = "hdrac"
        s.num_joints = 0
        log.write_event(600, CH.STATUS, s.encode())
        log.write_event(601, CH.STATE, good)
        log.close()
        with open(path, "rb") as f:
            whole = f.read()
        with open(path, "wb") as f:
            f.write(whole[:-9])   # the last event cut short
        msgs = self.assert_same(path)
        schemas = {m[4] for m in msgs}
        self.assertEqual(schemas, {"hdrac.joint_state_t", "hdrac.config_t", "hdrac.controller_status_t",
                                   export.RAW_SCHEMA})
        self.assertNotIn(601 * 1000, [m[7] for m in msgs])   # the cut event
        texts = [m[10] for m in msgs if m[4] == "hdrac.config_t"]
        self.assertEqual(len(texts), 4)
        self.assertIn(b'\\" and \\\\ and \\n\\t\\r\\b\\f \\u0001 \\u007f', texts[1])
        self.assertIn(b"\\u00e9 \\u221e \\ud83d\\ude00", texts[2])
        self.assertIn(b"\\ufffd", texts[3])
        self.assertEqual(sum(b'"num_joints":5,' in m[10] for m in msgs), 4)   # k = 5, 16, 27, 38
        # k = 3, 10, ..., 38: the garbage, the short state, the unknown bytes
        self.assertEqual(sum(m[4] == export.RAW_SCHEMA for m in msgs), 3 * 6)

    def test_doubles_spelled_as_repr(self):
        rng = np.random.default_rng(3)
        special = [0.0, -0.0, 1e16, 1e15, 9999999999999998.0, 1e-4, 1e-5, 0.0001234, 123456789012345680.0,
                   5e-324, 2.2250738585072014e-308, 1.7976931348623157e308, 0.1, 0.3, 1 / 3, 100.0, 1e22,
                   float("nan"), float("inf"), -float("inf"), 2.0 ** 53, 2.0 ** -1074, 1.5, -123.456]
        values = np.concatenate([special, rng.standard_normal(2000),
                                 rng.standard_normal(2000) * 10.0 ** rng.integers(-30, 30, 2000),
                                 np.frombuffer(rng.bytes(8 * 2000), dtype=np.float64),
                                 np.round(rng.standard_normal(2000), 3)])
        values = np.resize(values, (len(values) + 17) // 18 * 18)
        path = os.path.join(self.dir, "doubles.lcmlog")
        log = lcm.EventLog(path, "w", overwrite=True)
        for k, row in enumerate(values.reshape(-1, 18)):
            log.write_event(k, CH.STATE, state(k, row.tolist()).encode())
        log.close()
        msgs = self.assert_same(path)
        self.assertEqual(len(msgs), len(values) // 18)
        nonfinite = sum(not math.isfinite(v) for v in values)
        self.assertEqual(sum(m[10].count(b"null") for m in msgs), nonfinite)


if __name__ == "__main__":
    if os.environ.get("HDRAC_TEST_OUT"):
        shutil.rmtree(os.environ["HDRAC_TEST_OUT"], ignore_errors=True)
        os.makedirs(os.environ["HDRAC_TEST_OUT"])
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "support"))
    import unittest_main
    unittest_main.main()
