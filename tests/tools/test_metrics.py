"""tools/hdrac metrics on synthetic logs whose figures are known in closed form (synthlog.py)."""
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import synthlog  # noqa: E402
from hdrac_tools import channels as CH  # noqa: E402

HDRAC = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))), "tools", "hdrac")


def run(*args):
    return subprocess.run([HDRAC, *args], capture_output=True, text=True, timeout=120)


def metrics(path, *extra):
    r = run("metrics", path, *extra)
    if r.returncode != 0:
        raise AssertionError(f"metrics failed ({r.returncode}): {r.stderr}")
    return json.loads(r.stdout)


class Metrics(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.dir = tempfile.mkdtemp(prefix="hdrac-metrics-", dir=os.environ.get("HDRAC_TEST_OUT"))
        cls.log = synthlog.write(os.path.join(cls.dir, "synthetic.lcmlog"))
        cls.m = metrics(cls.log)

    def test_figures_match_the_closed_form(self):
        m = self.m
        exact = ("boundary_touches", "n_sign_changes", "rejected", "overruns", "state_seq_gaps",
                 "state_seq_missing", "state_repeats", "states_unanswered")
        for key in exact:
            self.assertEqual(m[key], synthlog.EXPECTED[key], key)
        for key in ("min_abs_N_m", "final_N_m", "first_within_1mm_s", "time_to_1mm_s", "final_error_m",
                    "final_wrist_radius_m", "final_circle_distance_m", "min_circle_distance_m",
                    "joint_speed_rms_last_1s_rad_s", "max_abs_qd4_last_1s_rad_s", "max_abs_qd6_last_1s_rad_s"):
            self.assertAlmostEqual(m[key], synthlog.EXPECTED[key], delta=1e-9 * max(1, abs(synthlog.EXPECTED[key])),
                                   msg=key)
        self.assertEqual(m["compute_ns"], synthlog.EXPECTED["compute_ns"])
        self.assertEqual(m["rejected_by"], synthlog.EXPECTED["rejected_by"])
        self.assertEqual(m["latency_ns"], {"p50": 50000.0, "p99": 50000.0, "max": 50000.0, "mean": 50000.0})
        self.assertEqual(m["lateness_ns"]["max"], 9000.0)
        self.assertEqual(m["plant_status"]["rejected_non_finite"], 3)
        self.assertEqual(m["plant_status"]["mode"], "lockstep")
        # the position figures: no stops in the synthetic run; joint 1 swings about 0 with amplitude
        # AMPLITUDES[0] / OMEGA within the PUMA's +-2.7925 rad, so it uses at most that share of its half-range
        self.assertEqual((m["joint_limit_hits"], m["joint_limit_hits_per_joint"]), (0, [0] * 6))
        used = m["position_range_used"]
        self.assertEqual(len(used), 6)
        self.assertLessEqual(used[0], synthlog.AMPLITUDES[0] / synthlog.OMEGA / 2.792526803190927 + 1e-12)
        self.assertGreater(used[0], 0.9 * synthlog.AMPLITUDES[0] / synthlog.OMEGA / 2.792526803190927)
        self.assertEqual(m["position_range_used_max"]["fraction"], max(used))
        self.assertEqual(m["messages"], synthlog.EXPECTED["messages"])

    def test_extras(self):
        m = self.m
        self.assertEqual((m["scheme"], m["variant"], m["damping"], m["task"], m["name"], m["mode"]),
                         ("darac", "dddlsm", "rho2", "position", "synthetic", "lockstep"))
        self.assertEqual(m["undecodable"], {CH.STATUS: 1})
        self.assertEqual(m["configs"], {"controller": 5, "plant": 5})
        self.assertEqual(m["faults"], {"statuses_with_faults": 5, "mask": 1, "first_s": 2.8})
        self.assertEqual(m["plant_flags"]["torque_clipped"], 10)
        self.assertEqual(m["plant_flags"]["resend"], 1)
        self.assertEqual(m["window_s"], [0.0, 4.0])
        self.assertAlmostEqual(m["final_distance_to_target_m"], synthlog.EXPECTED["final_error_m"], delta=1e-12)
        tgt = synthlog.target_position()
        for got, want in zip(m["final_target_m"], tgt):
            self.assertAlmostEqual(got, want, delta=1e-15)
        rms = [abs(a) / math.sqrt(2) for a in synthlog.AMPLITUDES]
        for got, want in zip(m["joint_speed_rms_per_joint_last_1s_rad_s"], rms):
            self.assertAlmostEqual(got, want, delta=1e-12)
        self.assertEqual(m["touch_threshold_m"], {"enter": 0.005, "exit": 0.01})
        self.assertFalse(m["target_inside_circle"])
        start = synthlog.wrist_center(0.0)
        first = next(k for k in range(synthlog.STEPS + 1) if k not in synthlog.DROPPED
                     and math.dist(synthlog.wrist_center(synthlog.t_of(k)), start) > 0.001)
        self.assertAlmostEqual(m["departure_1mm_s"], synthlog.t_of(first), delta=1e-12)
        self.assertNotIn("final_distance_to_nearest_boundary_point_m", m)

    def test_thresholds_and_window_are_options(self):
        # Without hysteresis (exit = enter) the dip to -1 mm after -8 mm counts as a touch of its own.
        m = metrics(self.log, "--touch-exit", "0.005")
        self.assertEqual(m["boundary_touches"], 4)
        # Up to t = 2.2 s: the error has only come down to 0.1 exp(-0.8) m.
        m = metrics(self.log, "--until", "2.2")
        self.assertEqual(m["window_s"], [0.0, 2.2])
        self.assertAlmostEqual(m["final_error_m"], 0.1 * math.exp(-0.8), delta=1e-12)
        self.assertIsNone(m["time_to_1mm_s"])
        self.assertIsNone(m["first_within_1mm_s"])
        self.assertEqual(m["boundary_touches"], 3)
        self.assertEqual(m["rejected"], 0)
        self.assertEqual(m["overruns"], 0)
        r = run("metrics", self.log, "--touch-enter", "0.02", "--touch-exit", "0.01")
        self.assertEqual(r.returncode, 2)
        self.assertIn("--touch-enter", r.stderr)

    def test_the_window_ends_at_the_configured_duration(self):
        path = synthlog.write(os.path.join(self.dir, "short.lcmlog"), config_duration=3.0)
        m = metrics(path)
        self.assertEqual(m["window_s"], [0.0, 3.0])
        self.assertEqual(m["scenario_duration_s"], 3.0)
        self.assertEqual(m["log_end_s"], 4.0)
        self.assertAlmostEqual(m["final_error_m"], 0.1 * math.exp(-4), delta=1e-12)
        self.assertIsNone(m["time_to_1mm_s"])
        m = metrics(path, "--until", "end")
        self.assertEqual(m["window_s"], [0.0, 4.0])
        self.assertAlmostEqual(m["time_to_1mm_s"], 3.5, delta=1e-9)
        r = run("metrics", path, "--until", "soon")
        self.assertEqual(r.returncode, 2)
        self.assertIn("expected seconds, config or end", r.stderr)

    def test_channel_prefix(self):
        path = synthlog.write(os.path.join(self.dir, "prefixed.lcmlog"), prefix="RUN7_", scheme="hdrac")
        m = metrics(path)
        self.assertEqual(m["channel_prefix"], "RUN7_")
        self.assertEqual(m["scheme"], "hdrac")
        self.assertEqual(m["boundary_touches"], 3)
        self.assertEqual(m["messages"]["RUN7_" + CH.STATE], 999)
        self.assertEqual(metrics(path, "--channel-prefix", "RUN7_")["boundary_touches"], 3)
        r = run("metrics", path, "--channel-prefix", "OTHER_")
        self.assertEqual(r.returncode, 2)
        self.assertIn("no hdrac channels with prefix 'OTHER_'", r.stderr)
        self.assertIn("'RUN7_'", r.stderr)

    def test_two_prefixes_need_a_choice(self):
        import lcm
        both = os.path.join(self.dir, "both.lcmlog")
        out = lcm.EventLog(both, "w", overwrite=True)
        for prefix in ("", "B_"):
            src = lcm.EventLog(self.log, "r")
            ev = src.read_next_event()
            while ev is not None:
                out.write_event(ev.timestamp, prefix + ev.channel, ev.data)
                ev = src.read_next_event()
            src.close()
        out.close()
        r = run("metrics", both)
        self.assertEqual(r.returncode, 2)
        self.assertIn("several prefixes", r.stderr)
        self.assertIn("--channel-prefix", r.stderr)
        self.assertEqual(metrics(both, "--channel-prefix", "B_")["messages"]["B_" + CH.STATE], 999)

    def test_status_strings_when_no_config_and_timing_in_the_status(self):
        path = synthlog.write(os.path.join(self.dir, "noconfig.lcmlog"), with_config=False, scheme="drrac",
                              damping="rho4", with_timing=False)
        m = metrics(path)
        self.assertEqual(m["compute_ns"], synthlog.EXPECTED["compute_ns"])
        self.assertEqual(m["rejected_by"], {"controller": 2})
        self.assertEqual(m["rejected"], 2)
        by_reason = m["controller_rejected_by_reason"]
        self.assertEqual((by_reason["seq"], by_reason["out_of_range"]), (1, 1))
        self.assertEqual(sum(by_reason.values()), 2)
        self.assertNotIn("latency_ns", m)
        self.assertEqual((m["scheme"], m["damping"]), ("drrac", "rho4"))
        self.assertEqual(m["configs"], {})
        self.assertNotIn("scenario_duration_s", m)

    def test_realtime_log(self):
        path = synthlog.write(os.path.join(self.dir, "rt.lcmlog"), realtime=True)
        m = metrics(path)
        self.assertEqual(m["mode"], "realtime")
        self.assertEqual(m["boundary_touches"], 3)
        # utime is wall time with up to ±150 µs of jitter (2.5 ms once): times move by at most that much.
        self.assertAlmostEqual(m["time_to_1mm_s"], 3.5, delta=200e-6)
        self.assertAlmostEqual(m["window_s"][1], 4.0, delta=200e-6)

    def test_a_log_cut_off_mid_event(self):
        # the synthetic log with its last event cut short by 7 bytes: read to the last whole event, the
        # cut bytes named; the same figures as the whole log but the last event's channel count
        with open(self.log, "rb") as f:
            whole = f.read()
        path = os.path.join(self.dir, "cut.lcmlog")
        with open(path, "wb") as f:
            f.write(whole[:-7])
        import lcm
        events = list(lcm.EventLog(self.log, "r"))
        last = events[-1]
        m = metrics(path)
        # an event: sync word 4, event number 8, timestamp 8, channel and data lengths 4 + 4, then both
        self.assertEqual(m["truncated_tail_bytes"], 28 + len(last.channel) + len(last.data) - 7)
        expect = dict(synthlog.EXPECTED["messages"])
        expect[last.channel] -= 1
        if not expect[last.channel]:
            del expect[last.channel]
        self.assertEqual(m["messages"], expect)
        self.assertNotIn("truncated_tail_bytes", self.m)

    def test_no_hdrac_channels(self):
        import lcm
        path = os.path.join(self.dir, "foreign.lcmlog")
        log = lcm.EventLog(path, "w", overwrite=True)
        log.write_event(1, "POSE", b"\x00" * 16)
        log.write_event(2, "CAMERA", b"\x01" * 16)
        log.close()
        r = run("metrics", path)
        self.assertEqual(r.returncode, 2)
        self.assertIn("no hdrac channels", r.stderr)
        self.assertIn("CAMERA, POSE", r.stderr)
        self.assertEqual(r.stdout, "")
        r = run("metrics", os.path.join(self.dir, "missing.lcmlog"))
        self.assertEqual(r.returncode, 2)
        self.assertIn("no such log file", r.stderr)
        with open(os.path.join(self.dir, "garbage.lcmlog"), "wb") as f:
            f.write(b"this is not an LCM log at all" * 10)
        r = run("metrics", os.path.join(self.dir, "garbage.lcmlog"))
        self.assertNotEqual(r.returncode, 0)
        self.assertNotIn("Traceback", r.stderr)


def with_sing_n(source, out, n_of_index):
    """source with each controller status's sing_N replaced by n_of_index(k), k the status's place among them
    (the one status that does not decode is copied as it is)."""
    import lcm
    from hdrac_tools.paths import import_types
    cls = import_types().controller_status_t
    src, dst = lcm.EventLog(source, "r"), lcm.EventLog(out, "w", overwrite=True)
    k = 0
    for e in src:
        data = e.data
        if e.channel == CH.STATUS:
            try:
                st = cls.decode(data)
            except ValueError:
                st = None
            if st is not None:
                st.sing_N = n_of_index(k)
                data = st.encode()
                k += 1
        dst.write_event(e.timestamp, e.channel, data)
    src.close()
    dst.close()
    return out


class Touches(unittest.TestCase):
    """boundary_touches counts entries into the |N| band from outside it: a run that starts in the band has
    not touched it until it leaves (|N| > 10 mm) and comes back (|N| < 5 mm)."""
    SERIES = {  # name: (sing_N by status index over a 5-repetition log of 5000 statuses, touches)
        "starts inside, stays": (lambda k: 0.0, 0),
        "starts inside, drifts within the exit band": (lambda k: 0.008 * math.sin(k / 300.0), 0),
        "starts inside, leaves for good": (lambda k: 0.0 if k < 2000 else 0.05, 0),
        "starts outside, enters once": (lambda k: -0.1 if k < 4200 else -0.002, 1),
        "starts inside, leaves, comes back": (lambda k: 0.001 if k < 1000 else 0.05 if k < 4500 else 0.002, 1),
        "starts inside, leaves, crosses N = 0": (lambda k: 0.0 if k < 1000 else 0.02 if k < 4500 else -0.02, 1),
    }

    def test_synthetic_series(self):
        from hdrac_tools import metrics as M
        import numpy as np
        for name, (n_of, want) in self.SERIES.items():
            n = np.array([n_of(k) for k in range(5000)])
            self.assertEqual(M.count_touches(n), want, name)

    def test_a_start_in_the_band_is_no_touch(self):
        from hdrac_tools.metrics import count_touches as metrics_count
        self.assertEqual(metrics_count([0.001, 0.002, 0.004]), 0)
        self.assertEqual(metrics_count([0.02, 0.004]), 1)
        self.assertEqual(metrics_count([0.001, 0.011, 0.004]), 1)
        self.assertEqual(metrics_count([0.001, 0.009, 0.004]), 0)   # never left: 9 mm is within the exit band
        self.assertEqual(metrics_count([0.007, 0.004]), 1)          # 7 mm is outside the 5 mm entry band
        self.assertEqual(metrics_count([-0.02, 0.02]), 1)           # a sign change alone
        self.assertEqual(metrics_count([]), 0)

    def test_streamed_and_from_tables(self):
        """The same counts from `tools/hdrac metrics` (accumulated chunk by chunk, the series crossing the 4096
        rows of a chunk) and from the tables, on logs whose statuses carry the series."""
        import longlog
        from hdrac_tools import metrics as M
        d = tempfile.mkdtemp(prefix="hdrac-metrics-touches-", dir=os.environ.get("HDRAC_TEST_OUT"))
        long = longlog.write(synthlog.write(os.path.join(d, "synth.lcmlog")), os.path.join(d, "long.lcmlog"), 5)
        for i, (name, (n_of, want)) in enumerate(self.SERIES.items()):
            path = with_sing_n(long, os.path.join(d, f"series{i}.lcmlog"), n_of)
            m = metrics(path, "--until", "end")
            self.assertGreater(m["messages"][CH.STATUS], 4096, name)
            self.assertEqual(m["boundary_touches"], want, name)
            tables = M.compute(M.read(path, until=None), until=None)
            self.assertEqual(tables["boundary_touches"], want, name)


class Projection(unittest.TestCase):
    """P(x_d), the nearest reachable point of the PUMA's wrist centre, on points whose answer is known."""

    def test_projection_onto_the_cylinder_and_the_sphere(self):
        import numpy as np
        from hdrac_tools.metrics import project_reachable
        r_cyl, r_sph = 0.15, 0.9
        xd = np.array([[0.3, 0.4, 0.2],       # reachable: itself
                       [0.06, 0.08, 0.5],     # inside the cylinder (r_xy 0.1): radially out to r_xy 0.15
                       [0.0, 0.0, 0.3],       # on the axis: onto the cylinder, at some azimuth
                       [0.6, 0.8, 0.0],       # beyond the sphere (|x| 1): onto it along the ray
                       [0.0, 0.03, 2.0]])     # beyond the sphere, its ray inside the cylinder: the rim
        p, where = project_reachable(xd, r_cyl, r_sph)
        self.assertEqual(where.tolist(), [0, 1, 1, 2, 2])
        np.testing.assert_allclose(p[0], xd[0], rtol=0, atol=0)
        np.testing.assert_allclose(p[1], [0.09, 0.12, 0.5], atol=1e-15)
        self.assertAlmostEqual(math.hypot(p[2][0], p[2][1]), r_cyl, delta=1e-15)
        self.assertEqual(p[2][2], 0.3)
        np.testing.assert_allclose(p[3], [0.54, 0.72, 0.0], atol=1e-15)
        np.testing.assert_allclose(p[4], [0.0, r_cyl, math.sqrt(r_sph ** 2 - r_cyl ** 2)], atol=1e-15)


class Unchanged(unittest.TestCase):
    """Every figure of metrics, to the last bit (the JSON text, floats as repr), as the expected documents in
    tests/data/metrics/ hold them: the goldens, and synthetic logs of 4 s and of 80 s (20 runs back to back)."""
    EXPECTED = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "data", "metrics")

    def check(self, path, name, cwd=None):
        r = subprocess.run([HDRAC, "metrics", path], capture_output=True, text=True, timeout=300, cwd=cwd)
        self.assertEqual(r.returncode, 0, r.stderr)
        got = json.loads(r.stdout)
        with open(os.path.join(self.EXPECTED, name + ".json")) as f:
            want = json.load(f)
        got["log"], want["log"] = os.path.basename(got["log"]), os.path.basename(want["log"])
        self.assertEqual(json.dumps(got, indent=2), json.dumps(want, indent=2), name)

    def test_goldens(self):
        repo = os.path.dirname(os.path.dirname(os.path.dirname(self.EXPECTED)))
        names = sorted(n[:-5] for n in os.listdir(self.EXPECTED) if not n.startswith("synth"))
        self.assertEqual(names, sorted(n[:-7] for n in os.listdir(os.path.join(repo, "tests", "data"))
                                       if n.endswith(".lcmlog")))
        for name in names:
            self.check(os.path.join("tests", "data", name + ".lcmlog"), name, cwd=repo)

    def test_synthetic_short_and_long(self):
        import longlog
        d = tempfile.mkdtemp(prefix="hdrac-metrics-same-", dir=os.environ.get("HDRAC_TEST_OUT"))
        short = synthlog.write(os.path.join(d, "synth.lcmlog"))
        self.check(short, "synth")
        self.check(synthlog.write(os.path.join(d, "synth-rt.lcmlog"), scheme="hdrac", realtime=True), "synth-rt")
        self.check(longlog.write(short, os.path.join(d, "synth-long.lcmlog"), 20), "synth-long")


if __name__ == "__main__":
    if os.environ.get("HDRAC_TEST_OUT"):  # a fresh output folder per run
        shutil.rmtree(os.environ["HDRAC_TEST_OUT"], ignore_errors=True)
        os.makedirs(os.environ["HDRAC_TEST_OUT"])
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "support"))
    import unittest_main
    unittest_main.main()
