"""tools/hdrac metrics keeps the run's window, not its log: on a synthetic run repeated back to back
(longlog.py) to 1 and to 4 minutes, whose configured duration is the first repetition's, the 4-minute run's
peak RSS (wait4's ru_maxrss) is within MARGIN of the 1-minute run's, and both read every message. The window
is the first controller configuration's duration: when the last one states another, the figures are still
those of the whole log cut at the last one's."""
import json
import os
import shutil
import subprocess
import sys
import tempfile
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import lcm  # noqa: E402
import longlog  # noqa: E402
import synthlog  # noqa: E402
from hdrac_tools import channels as CH, logread, metrics  # noqa: E402
from hdrac_tools.paths import import_types  # noqa: E402

HDRAC = os.environ.get("HDRAC_METRICS_TOOL") or os.path.join(
    os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))), "tools", "hdrac")
MARGIN = 1.25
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


class MetricsMemory(unittest.TestCase):
    def test_peak_rss_does_not_grow_with_the_log(self):
        d = tempfile.mkdtemp(prefix="hdrac-metrics-memory-", dir=os.environ.get("HDRAC_TEST_OUT"))
        short = synthlog.write(os.path.join(d, "synth.lcmlog"))
        runs = {}
        for minutes in (1, 4):
            repeat = int(round(minutes * 60 / SOURCE_S))
            path = longlog.write(short, os.path.join(d, f"synth-{minutes}min.lcmlog"), repeat)
            text, rss = peak_rss_mib([HDRAC, "metrics", path])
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
        self.assertEqual(m1["window_s"], m4["window_s"])
        self.assertEqual(m1["scenario_duration_s"], SOURCE_S)
        self.assertLessEqual(rss4, MARGIN * rss1, f"peak RSS {rss1:.1f} MiB on 1 min, {rss4:.1f} MiB on 4 min")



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
