"""tools/hdrac metrics accumulates its figures as it reads (metrics_stream), so memory does not grow with the
window: on a synthetic run repeated back to back (longlog.py) to 1 and to 4 minutes, the 4-minute run's peak
RSS (wait4's ru_maxrss) is within MARGIN of the 1-minute run's, both with the configured duration (the first
repetition's) and with --until end (the window the whole log), and both read every message; what the stream
holds that grows with the window stays within BYTES_PER_STATUS (the path's error columns). Its figures are
those computed from the tables, to the last bit, for every kind of window, with and without a trajectory, and
when the stream cannot be exact (states going back in time at the end) metrics computes from the tables. The
window is the first controller configuration's duration: when the last one states another, the figures are
still those of the whole log cut at the last one's."""
import json
import os
import shutil
import subprocess
import sys
import tempfile
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import lcm  # noqa: E402
import numpy as np  # noqa: E402
import longlog  # noqa: E402
import synthlog  # noqa: E402
from hdrac_tools import channels as CH, logread, metrics  # noqa: E402
from hdrac_tools.paths import import_types  # noqa: E402

HDRAC = os.environ.get("HDRAC_METRICS_TOOL") or os.path.join(
    os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))), "tools", "hdrac")
MARGIN = 1.25
BYTES_PER_STATUS = 30
SOURCE_S = synthlog.STEPS * synthlog.PERIOD_US / 1e6


def peak_rss_mib(argv):
    """(stdout, peak RSS in MiB) of one child."""
    with tempfile.TemporaryFile() as out:
        p = subprocess.Popen(argv, stdout=out, stderr=subprocess.DEVNULL)
        _, status, usage = os.wait4(p.pid, 0)
        p.returncode = os.waitstatus_to_exitcode(status)
        if p.returncode != 0:
            raise AssertionError(f"{argv} failed ({p.returncode})")
        out.seek(0)
        return out.read().decode(), usage.ru_maxrss / 1024.0


def with_trajectory(source, out):
    """source with a trajectory in every controller configuration (the path figures of its statuses: x_d = 0,
    inside the PUMA's cylinder)."""
    src, dst = lcm.EventLog(source, "r"), lcm.EventLog(out, "w", overwrite=True)
    for e in src:
        data = e.data
        if e.channel.endswith(CH.CONFIG):
            c = import_types().config_t.decode(data)
            if c.source == "controller":
                cfg = json.loads(c.text)
                cfg["trajectory"] = {"kind": "line"}
                c.text = json.dumps(cfg)
                data = c.encode()
        dst.write_event(e.timestamp, e.channel, data)
    src.close()
    dst.close()
    return out


def same_as_tables(test, path, until):
    """metrics.figures(path, until) streamed, and equal, JSON text, to compute on the tables."""
    log, got = metrics.figures(path, until=until)
    test.assertTrue(log.sink is not None and not log.has("state") and not log.has("status"), (path, until))
    want = metrics.compute(metrics.read(path, until=until), until=until)
    test.assertEqual(json.dumps(got, indent=1), json.dumps(want, indent=1), (path, until))
    return log, got


class MetricsMemory(unittest.TestCase):
    def test_peak_rss_does_not_grow_with_the_log(self):
        self.check_flat([])

    def test_peak_rss_does_not_grow_with_the_whole_log_as_window(self):
        m1, m4 = self.check_flat(["--until", "end"])
        self.assertGreater(m4["window_s"][1], 3.9 * m1["window_s"][1])

    def test_held_bytes_per_status(self):
        d = tempfile.mkdtemp(prefix="hdrac-metrics-bytes-", dir=os.environ.get("HDRAC_TEST_OUT"))
        path = longlog.write(with_trajectory(synthlog.write(os.path.join(d, "synth.lcmlog")),
                                             os.path.join(d, "path.lcmlog")), os.path.join(d, "path-long.lcmlog"), 30)
        log, got = same_as_tables(self, path, None)
        self.assertIn("projection_error_rms_m", got["path"])
        statuses = log.counts[CH.STATUS] - got.get("undecodable", {}).get(CH.STATUS, 0)
        held = log.sink.kept_bytes()
        self.assertLessEqual(held, BYTES_PER_STATUS * statuses, f"{held} bytes for {statuses} statuses")
        self.assertGreater(held, 17 * statuses)   # the tracking and projection errors, where x_d is

    def check_flat(self, extra):
        d = tempfile.mkdtemp(prefix="hdrac-metrics-memory-", dir=os.environ.get("HDRAC_TEST_OUT"))
        short = synthlog.write(os.path.join(d, "synth.lcmlog"))
        runs = {}
        for minutes in (1, 4):
            repeat = int(round(minutes * 60 / SOURCE_S))
            path = longlog.write(short, os.path.join(d, f"synth-{minutes}min.lcmlog"), repeat)
            text, rss = peak_rss_mib([HDRAC, "metrics", path] + extra)
            runs[minutes] = (json.loads(text), rss, repeat)
            os.unlink(path)
        (m1, rss1, rep1), (m4, rss4, rep4) = runs[1], runs[4]
        # the whole of each log was read: its messages counted, its last state's time reported
        single = json.loads(peak_rss_mib([HDRAC, "metrics", short])[0])
        for channel, n in single["messages"].items():
            if channel.endswith("HDRAC_CONFIG"):
                continue  # longlog writes the configurations once
            self.assertEqual(m1["messages"][channel], rep1 * n, channel)
            self.assertEqual(m4["messages"][channel], rep4 * n, channel)
        self.assertGreater(m4["log_end_s"], 3.9 * m1["log_end_s"])
        # the figures are of the configured window, the same in both
        if not extra:
            self.assertEqual(m1["window_s"], m4["window_s"])
        self.assertEqual(m1["scenario_duration_s"], SOURCE_S)
        self.assertLessEqual(rss4, MARGIN * rss1, f"peak RSS {rss1:.1f} MiB on 1 min, {rss4:.1f} MiB on 4 min")
        return m1, m4


class StreamedAsTables(unittest.TestCase):
    def test_every_window(self):
        d = tempfile.mkdtemp(prefix="hdrac-metrics-stream-", dir=os.environ.get("HDRAC_TEST_OUT"))
        short = synthlog.write(os.path.join(d, "synth.lcmlog"))
        rt = synthlog.write(os.path.join(d, "synth-rt.lcmlog"), scheme="hdrac", realtime=True)
        logs = [short, rt, longlog.write(short, os.path.join(d, "long.lcmlog"), 6),
                with_trajectory(short, os.path.join(d, "path.lcmlog")),
                with_trajectory(rt, os.path.join(d, "path-rt.lcmlog"))]
        for path in logs:
            for until in ("config", None, 0.0, 1.5, 2.0, 10.0):
                same_as_tables(self, path, until)

    def test_states_back_in_time_at_the_end(self):
        """A last state 40 s before the newest: its last second was let go as the log was read, so the stream
        declines and metrics computes from the tables."""
        d = tempfile.mkdtemp(prefix="hdrac-metrics-stream-", dir=os.environ.get("HDRAC_TEST_OUT"))
        long = longlog.write(synthlog.write(os.path.join(d, "synth.lcmlog")), os.path.join(d, "long.lcmlog"), 20)
        path = os.path.join(d, "back.lcmlog")
        src, dst = lcm.EventLog(long, "r"), lcm.EventLog(path, "w", overwrite=True)
        last = None
        for e in src:
            dst.write_event(e.timestamp, e.channel, e.data)
            if e.channel == CH.STATE:
                last = (e.timestamp, import_types().joint_state_t.decode(e.data))
        src.close()
        ts, s = last
        s.utime -= 40_000_000
        s.seq += 1
        dst.write_event(ts + 1000, CH.STATE, s.encode())
        dst.close()
        from hdrac_tools.metrics_stream import Stream
        window = logread.Window(None, last=("plant_status",))
        log = logread.read_log(path, columns=metrics.columns_used(), window=window, sink=lambda p: Stream(window, p))
        self.assertIsNone(log.sink.figures(log, None))
        log, got = metrics.figures(path, until=None)
        self.assertTrue(log.has("state"))   # read into tables
        self.assertEqual(json.dumps(got), json.dumps(metrics.compute(metrics.read(path, until=None), until=None)))


class Accumulators(unittest.TestCase):
    def test_counts_give_numpys_percentiles(self):
        from hdrac_tools.metrics_stream import Counts
        rng = np.random.default_rng(3)
        for n in (1, 2, 3, 7, 100, 101, 4097, 20000):
            v = rng.integers(-50, 10**6, n) if n % 2 else rng.integers(0, 30, n)
            c = Counts()
            for part in np.array_split(v, 5):
                c.add(part)
            self.assertEqual(c.percentiles(), metrics._percentiles(v), n)

    def test_runs_give_setdiff1d(self):
        from hdrac_tools.metrics_stream import Runs
        rng = np.random.default_rng(4)
        for trial in range(200):
            a = np.concatenate([np.arange(rng.integers(0, 50), rng.integers(50, 400)), rng.integers(-5, 500, 30)])
            b = np.concatenate([np.arange(rng.integers(0, 100), rng.integers(100, 450)), rng.integers(-5, 500, 30)])
            ra, rb = Runs(), Runs()
            for part in np.array_split(rng.permutation(a), 70):
                ra.add(part)
            for part in np.array_split(b, 3):
                rb.add(part)
            self.assertEqual(ra.size_without(rb), np.setdiff1d(a, b).size, trial)
            self.assertEqual(ra.size(), np.unique(a).size, trial)



def with_controller_config(source, out, duration, first):
    """source with one more controller HDRAC_CONFIG stating duration, before its first event or after its
    last."""
    c = import_types().config_t()
    c.source, c.text = "controller", json.dumps({"name": "synthetic", "duration": duration})
    src, dst = lcm.EventLog(source, "r"), lcm.EventLog(out, "w", overwrite=True)
    evs = list(src)
    src.close()
    extra = (evs[0].timestamp if first else evs[-1].timestamp, CH.CONFIG, c.encode())
    for ts, channel, data in ([extra] if first else []) + [(e.timestamp, e.channel, e.data) for e in evs] + (
            [] if first else [extra]):
        dst.write_event(ts, channel, data)
    dst.close()
    return out


class WindowFromConfigs(unittest.TestCase):
    def test_a_later_configuration_moves_the_window(self):
        d = tempfile.mkdtemp(prefix="hdrac-metrics-window-", dir=os.environ.get("HDRAC_TEST_OUT"))
        short = synthlog.write(os.path.join(d, "synth.lcmlog"))
        for name, duration, first in (("longer", 2.0, True), ("shorter", 2.0, False)):
            path = with_controller_config(short, os.path.join(d, f"{name}.lcmlog"), duration, first)
            whole = metrics.compute(logread.read_log(path, columns=metrics.columns_used()))
            windowed = metrics.compute(metrics.read(path))
            self.assertEqual(json.dumps(windowed), json.dumps(whole), name)
            end = windowed["window_s"][1]
            self.assertTrue(3.9 < end <= SOURCE_S if first else 1.9 < end <= 2.0, (name, end))

    def test_a_table_all_after_the_window(self):
        """States only from 5 s on, statuses only to 10 s, the window 4 s: the state table keeps no row, the
        log's end is still its last state's."""
        d = tempfile.mkdtemp(prefix="hdrac-metrics-window-", dir=os.environ.get("HDRAC_TEST_OUT"))
        long = longlog.write(synthlog.write(os.path.join(d, "synth.lcmlog")), os.path.join(d, "long.lcmlog"), 3)
        path = os.path.join(d, "late-states.lcmlog")
        src, dst = lcm.EventLog(long, "r"), lcm.EventLog(path, "w", overwrite=True)
        t0 = None
        for e in src:
            if e.channel in (CH.STATE, CH.STATUS):
                utime = int.from_bytes(e.data[8:16], "big", signed=True)
                t0 = utime if t0 is None else t0
                if (utime - t0 < 5_000_000) if e.channel == CH.STATE else (utime - t0 > 10_000_000):
                    continue
            dst.write_event(e.timestamp, e.channel, e.data)
        src.close()
        dst.close()
        whole = metrics.compute(logread.read_log(path, columns=metrics.columns_used()))
        windowed = metrics.compute(metrics.read(path))
        self.assertEqual(json.dumps(windowed), json.dumps(whole))
        self.assertIsNone(windowed["joint_speed_rms_last_1s_rad_s"])
        self.assertGreater(windowed["log_end_s"], 11.0)


if __name__ == "__main__":
    if os.environ.get("HDRAC_TEST_OUT"):
        shutil.rmtree(os.environ["HDRAC_TEST_OUT"], ignore_errors=True)
        os.makedirs(os.environ["HDRAC_TEST_OUT"])
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "support"))
    import unittest_main
    unittest_main.main()
