"""logread's column decoding (payloads laid over numpy dtypes a chunk at a time) against the generated
decoder, message by message: on the synthetic run, on a log whose payloads of one length mix good messages,
garbage and a message of another shape, and across many small chunks, so that every path (a chunk by its
layout, a chunk message by message, columns growing, rows put back in log order) is compared."""
import os
import random
import sys
import tempfile
import unittest

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import synthlog  # noqa: E402
import lcm  # noqa: E402
from hdrac import controller_status_t, joint_state_t  # noqa: E402
from hdrac_tools import channels as CH, logread  # noqa: E402


def reference(path):
    """Every table as _table over the generated decoder's messages, and the undecodable counts."""
    types = logread.import_types()
    msgs, bad = {}, {}
    for ev in lcm.EventLog(path, "r"):
        split = logread.split_channel(ev.channel)
        if split is None or split[1] not in logread.TABLES:
            continue
        cls = getattr(types, logread.CHANNEL_TYPES[split[1]])
        try:
            msgs.setdefault(split[1], []).append((ev.timestamp, cls.decode(ev.data)))
        except ValueError:
            bad[ev.channel] = bad.get(ev.channel, 0) + 1
    tables = {}
    for name, table in logread.TABLES.items():
        cls = getattr(types, logread.CHANNEL_TYPES[name])
        tables[table] = logread._table(path, name, cls, msgs.get(name, []))
    return tables, bad


def state(seq, n=6, scale=1.0):
    m = joint_state_t()
    m.utime, m.seq, m.num_joints = 1000 * seq, seq, n
    m.position = [scale * (seq + i) for i in range(n)]
    m.velocity = [float("nan") if seq == 7 else -scale * i for i in range(n)]
    m.torque_applied = [0.5 * i for i in range(n)]
    m.flags = seq % 3
    return m


def status(seq, scheme, cls=controller_status_t):
    m = cls()
    m.utime, m.state_seq = 1000 * seq, seq
    m.scheme, m.variant, m.damping, m.task, m.limits = scheme, "svd", "rho2", "position", "ignore"
    m.num_joints = 6
    for f, t, d in zip(m.__slots__, m.__typenames__, m.__dimensions__):
        if d == ["num_joints"]:
            setattr(m, f, [float(seq)] * 6 if t == "double" else [seq] * 6)
    return m


class ColumnsMatchTheDecoder(unittest.TestCase):
    def assert_same(self, path):
        log = logread.read_log(path, None)
        tables, bad = reference(path)
        for table, ref in tables.items():
            got = getattr(log, table)
            self.assertEqual(sorted(got), sorted(ref), table)
            for key, col in ref.items():
                self.assertEqual(got[key].dtype, col.dtype, (table, key))
                self.assertEqual(got[key].shape, col.shape, (table, key))
                if col.dtype == object:
                    self.assertEqual(got[key].tolist(), col.tolist(), (table, key))
                else:  # to the bit, NaN included
                    self.assertEqual(np.ascontiguousarray(got[key]).tobytes(), np.ascontiguousarray(col).tobytes(),
                                     (table, key))
        self.assertEqual(log.undecodable, bad)
        return log

    def test_the_synthetic_run(self):
        with tempfile.TemporaryDirectory() as d:
            self.assert_same(synthlog.write(os.path.join(d, "s.lcmlog")))

    def test_garbage_of_the_same_length_other_shapes_and_many_chunks(self):
        old = logread.CHUNK
        try:
            for chunk in (3, 4, 5, 7):  # many chunks, the garbage at every place in one: first, inside, last
                with self.subTest(chunk=chunk):
                    logread.CHUNK = chunk
                    self.mixed_log()
        finally:
            logread.CHUNK = old

    def mixed_log(self):
        rnd = random.Random(5)
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "mixed.lcmlog")
            log = lcm.EventLog(path, "w", overwrite=True)
            good = state(1).encode()
            for k in range(40):
                log.write_event(k, CH.STATE, state(k).encode())
                log.write_event(k, CH.STATUS, status(k, "hdrac" if k % 2 else "darac").encode())
                if k % 9 == 4:  # random bytes as long as a state
                    log.write_event(k, CH.STATE, rnd.randbytes(len(good)))
                if k % 7 == 2:  # a state but for its fingerprint
                    log.write_event(k, CH.STATE, b"\xff" * 8 + good[8:])
                if k % 13 == 6:  # a second state of seq k, with values near the largest double
                    log.write_event(k, CH.STATE, state(k, scale=1e300).encode())
                if k == 20:  # a status whose names are longer: another length, another layout
                    log.write_event(k, CH.STATUS, status(k, "hdrac-long-name").encode())
            log.close()
            out = self.assert_same(path)
        self.assertEqual(out.undecodable, {CH.STATE: 4 + 6})  # k = 4, 13, 22, 31; 2, 9, 16, 23, 30, 37
        self.assertEqual(len(out.state["seq"]), 40 + 3)         # k = 6, 19, 32 twice
        row7 = int(np.flatnonzero(out.state["seq"] == 7)[0])
        self.assertTrue(np.isnan(out.state["velocity"][row7]).all())
        self.assertEqual(out.status["scheme"][:3].tolist(), ["darac", "hdrac", "darac"])
        self.assertEqual(out.status_strings["scheme"], "hdrac")

    def test_an_older_plant_status_is_read(self):
        """HDRAC_PLANT_STATUS in the layout before the joint stops (lcmtypes/legacy/plant_status_2026_12_24_t, its fingerprint): read,
        the counters it lacks 0; a current one beside it keeps its own."""
        from hdrac import plant_status_t
        from hdrac_legacy.plant_status_2026_12_24_t import plant_status_2026_12_24_t as plant_status_v1_t
        self.assertNotEqual(plant_status_t._get_packed_fingerprint(), plant_status_v1_t._get_packed_fingerprint())
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "old.lcmlog")
            log = lcm.EventLog(path, "w", overwrite=True)
            for k in range(5):
                log.write_event(k, CH.STATE, state(k).encode())
                o = plant_status_v1_t()
                o.utime, o.seq, o.mode, o.clipped, o.publish_errors = 1000 * k, k, "lockstep", 2 * k, 7
                log.write_event(k, CH.PLANT_STATUS, o.encode())
            n = plant_status_t()
            n.utime, n.seq, n.mode, n.limit_hits, n.joint_limit_hits = 5000, 5, "lockstep", 3, [0, 0, 0, 3, 0, 0, 0]
            log.write_event(5, CH.PLANT_STATUS, n.encode())
            log.close()
            out = logread.read_log(path, None)
        self.assertEqual(out.undecodable, {})
        ps = out.plant_status
        self.assertEqual(ps["clipped"].tolist(), [0, 2, 4, 6, 8, 0])
        self.assertEqual(ps["publish_errors"].tolist(), [7] * 5 + [0])
        self.assertEqual(ps["limit_hits"].tolist(), [0] * 5 + [3])
        self.assertEqual(ps["joint_limit_hits"].shape, (6, 7))
        self.assertEqual(ps["joint_limit_hits"][5].tolist(), [0, 0, 0, 3, 0, 0, 0])

    def test_older_status_layouts(self):
        """A log of an earlier HDRAC_STATUS layout (lcmtypes/legacy/) is read with it: its columns are the
        generated decoder's of that layout, the fields it lacks are absent, nothing is undecodable; a log of
        the current layout is read with the current one."""
        import importlib
        for type_name in logread.LEGACY_TYPES[CH.STATUS]:
            with self.subTest(layout=type_name), tempfile.TemporaryDirectory() as d:
                cls = getattr(importlib.import_module(f"hdrac_legacy.{type_name}"), type_name)
                self.assertNotEqual(cls._get_packed_fingerprint(), controller_status_t._get_packed_fingerprint())
                path = os.path.join(d, "old.lcmlog")
                log = lcm.EventLog(path, "w", overwrite=True)
                msgs = []
                for k in range(30):
                    m = status(k, "hdrac", cls)
                    m.wrist_center = [0.01 * k, -0.02 * k, 0.5]
                    if "desired_position" in cls.__slots__:
                        m.desired_position = [0.1, 0.2, 0.003 * k]
                    msgs.append((k, m))
                    log.write_event(k, CH.STATE, state(k).encode())
                    log.write_event(k, CH.STATUS, m.encode())
                log.close()
                out = logread.read_log(path, None)
                self.assertEqual(out.undecodable, {})
                self.assertEqual(out.layouts, {CH.STATUS: type_name})
                ref = logread._table(path, CH.STATUS, cls, msgs)
                self.assertEqual(sorted(out.status), sorted(ref))
                for key, col in ref.items():
                    if col.dtype == object:
                        self.assertEqual(out.status[key].tolist(), col.tolist(), key)
                    else:
                        self.assertEqual(np.ascontiguousarray(out.status[key]).tobytes(), np.ascontiguousarray(col).tobytes(), key)
                self.assertNotIn("desired_orientation", out.status)
                for field in ("segment", "desired_position"):
                    self.assertEqual(field in out.status, field in cls.__slots__, field)
        with tempfile.TemporaryDirectory() as d:
            out = logread.read_log(synthlog.write(os.path.join(d, "s.lcmlog")), None)
            self.assertEqual(out.layouts, {})
            self.assertIn("segment", out.status)
            self.assertIn("desired_orientation", out.status)

    def test_an_array_that_changes_size_is_an_error(self):
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "sizes.lcmlog")
            log = lcm.EventLog(path, "w", overwrite=True)
            log.write_event(1, CH.STATE, state(1, n=6).encode())
            log.write_event(2, CH.STATE, state(2, n=7).encode())
            log.close()
            with self.assertRaisesRegex(logread.ToolError, r"HDRAC_STATE.position changes size within the log \(\[6, 7\]\)"):
                logread.read_log(path, None)


if __name__ == "__main__":
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "support"))
    import unittest_main
    unittest_main.main()
