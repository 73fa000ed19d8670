"""tools/hdrac metrics on a log without a controller configuration or without statuses: the stream waits for
them at most SETTLE_ROWS rows, then settles (metrics.figures, logread.Window.settle_rows), so memory stays
bounded on such a log too, and its figures are still those computed from the tables."""
import os
import shutil
import sys
import tempfile
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import lcm  # noqa: E402
import longlog  # noqa: E402
import synthlog  # noqa: E402
from hdrac_tools import channels as CH, logread, metrics  # noqa: E402
from test_metrics_memory import MARGIN, SOURCE_S, same_as_tables  # noqa: E402


def without(source, out, channels=(CH.CONFIG, CH.STATUS), late=None, states_from_us=None):
    """source without the messages on channels (and the states before utime states_from_us); late (a channel,
    a number of events): that channel's messages held back until that many other events are written, then
    written in their order."""
    src, dst = lcm.EventLog(source, "r"), lcm.EventLog(out, "w", overwrite=True)
    held, n = [], 0
    for e in src:
        if e.channel in channels:
            continue
        if (states_from_us is not None and e.channel == CH.STATE
                and int.from_bytes(e.data[8:16], "big", signed=True) < states_from_us):
            continue
        if late is not None and e.channel == late[0] and n < late[1]:
            held.append((e.channel, e.data))
            continue
        dst.write_event(e.timestamp, e.channel, e.data)
        n += 1
        if late is not None and n == late[1]:
            for channel, data in held:
                dst.write_event(e.timestamp, channel, data)
    if late is not None and n < late[1]:
        raise AssertionError(f"{source}: {n} events, fewer than {late[1]}")
    src.close()
    dst.close()
    return out


def traced_peak(fn):
    """(fn(), the peak of tracemalloc's traced memory while it ran, bytes)."""
    import tracemalloc
    tracemalloc.start()
    try:
        result = fn()
        return result, tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def first_reading(path):
    """The window of metrics.figures' first reading of path, once it is read."""
    from hdrac_tools.metrics_stream import Stream
    window = logread.Window(last=("plant_status",), from_config=metrics._duration, settle_rows=metrics.SETTLE_ROWS)
    logread.read_log(path, columns=metrics.columns_used(), window=window, sink=lambda p: Stream(window, p))
    return window


class WithoutConfigOrStatus(unittest.TestCase):
    """A log without a controller configuration, or without statuses: the stream holds at most SETTLE_ROWS
    rows (and a chunk of each table) while it waits for them, then settles on the end of the log as the window
    and the first state as the first time, and its figures are still those of the tables."""

    @classmethod
    def setUpClass(cls):
        cls.dir = tempfile.mkdtemp(prefix="hdrac-metrics-settle-", dir=os.environ.get("HDRAC_TEST_OUT"))
        cls.short = synthlog.write(os.path.join(cls.dir, "synth.lcmlog"))

    def test_80000_states_stay_bounded(self):
        bare = without(self.short, os.path.join(self.dir, "bare.lcmlog"))
        peaks, states = {}, {}
        for repeat in (25, 81):
            path = longlog.write(bare, os.path.join(self.dir, f"bare-{repeat}.lcmlog"), repeat)
            (log, m), peaks[repeat] = traced_peak(lambda: metrics.figures(path))
            os.unlink(path)
            states[repeat] = m["messages"][CH.STATE]
            self.assertIsNotNone(log.sink)                       # streamed, not read into tables
            self.assertLessEqual(log.sink.held_rows_max, metrics.SETTLE_ROWS + 5 * logread.CHUNK)
            self.assertLessEqual(len(log.plant_status["utime"]), logread.CHUNK)
            self.assertEqual(m["configs"], {})
            self.assertNotIn(CH.STATUS, m["messages"])
            self.assertNotIn("scenario_duration_s", m)           # no configuration: the window is the log
            self.assertEqual(m["window_s"][1], m["log_end_s"])
            self.assertIsNone(m["boundary_touches"])             # no status: no status figure
            self.assertIsNotNone(m["joint_speed_rms_last_1s_rad_s"])
        self.assertGreaterEqual(states[81], 4 * metrics.SETTLE_ROWS)
        self.assertLessEqual(peaks[81], MARGIN * peaks[25],
                             f"peak {peaks[25] / 2**20:.1f} MiB for {states[25]} states, "
                             f"{peaks[81] / 2**20:.1f} MiB for {states[81]}")

    def test_same_as_tables(self):
        """Beyond SETTLE_ROWS rows: no configuration and no status; no configuration; no status; statuses that
        begin late (the first time still the first state's); statuses that begin late, before the first state
        (the first time moved: read again); a configuration that comes late (the window it states: read
        again)."""
        long = longlog.write(self.short, os.path.join(self.dir, "long.lcmlog"), 12)
        cases = {"bare": {}, "no-config": {"channels": (CH.CONFIG,)}, "no-status": {"channels": (CH.STATUS,)},
                 "late-status": {"channels": (), "late": (CH.STATUS, 2 * metrics.SETTLE_ROWS)},
                 "late-early-status": {"channels": (), "late": (CH.STATUS, 2 * metrics.SETTLE_ROWS),
                                       "states_from_us": 1_000_000},
                 "late-config": {"channels": (), "late": (CH.CONFIG, 2 * metrics.SETTLE_ROWS)}}
        for name, kw in cases.items():
            path = without(long, os.path.join(self.dir, f"{name}.lcmlog"), **kw)
            window = first_reading(path)
            self.assertIn("", window.whole, name)   # it settled
            if name in ("late-early-status", "late-config"):  # and the log said otherwise: read again
                self.assertIsNotNone(window.contradicted, name)
            else:
                self.assertIsNone(window.contradicted, name)
            for until in ("config", None, 2.0):
                log, got = same_as_tables(self, path, until)
                self.assertLessEqual(log.sink.held_rows_max, metrics.SETTLE_ROWS + 5 * logread.CHUNK, name)
            if name == "late-config":
                self.assertEqual(got["scenario_duration_s"], SOURCE_S)
                self.assertLessEqual(metrics.figures(path)[1]["window_s"][1], SOURCE_S)


if __name__ == "__main__":
    if os.environ.get("HDRAC_TEST_OUT"):
        shutil.rmtree(os.environ["HDRAC_TEST_OUT"], ignore_errors=True)
        os.makedirs(os.environ["HDRAC_TEST_OUT"])
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "support"))
    import unittest_main
    unittest_main.main()
