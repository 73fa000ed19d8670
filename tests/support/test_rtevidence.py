"""The excuse rule of tests/rt-evidence on synthetic inputs: overlap of a stall and a bound's window, the
stall's length against the bound, non-timing failures never excused, at most one rerun (the wrapper run on
a fake test and a fake probe), and CheckLog's output (what the tests print)."""
import contextlib
import io
import json
import os
import signal
import subprocess
import sys
import tempfile
import textwrap
import time
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import rtevidence as R  # noqa: E402

WRAPPER = os.path.join(os.path.dirname(HERE), "rt-evidence")
PROBE = os.environ.get("HDRAC_STALL_PROBE", os.path.join(os.path.dirname(os.path.dirname(HERE)), "build", "bin", "stall_probe"))


def probe(*stalls):
    return R.Probe({"policy": "fifo", "priority": "80", "cpus": "2", "threshold_us": "1000"},
                   [R.Stall(cpu, start, ms) for cpu, start, ms in stalls])


def output(*bounds, failed=None, nbounds=None):
    """The lines of a test that failed the given bounds (and failed - nbounds other checks)."""
    lines = [f"FAIL {b.check}\n" for b in bounds] + [b.line() + "\n" for b in bounds]
    nb = len(bounds) if nbounds is None else nbounds
    lines.append(R.summary_line(nb if failed is None else failed, nb) + "\n")
    return lines


WATCHDOG = R.Bound("fault within 3 periods + 10 ms", 13.0, 24.0, 100.000, 100.024)


class Overlap(unittest.TestCase):
    def test_inside_across_and_outside(self):
        b = R.Bound("x", 5.0, 9.0, 10.0, 11.0)
        self.assertTrue(R.overlaps(R.Stall(0, 10.5, 1.0), b))        # inside
        self.assertTrue(R.overlaps(R.Stall(0, 9.99, 20.0), b))       # begins before, ends inside
        self.assertTrue(R.overlaps(R.Stall(0, 10.999, 50.0), b))     # begins inside, ends after
        self.assertTrue(R.overlaps(R.Stall(0, 9.0, 3000.0), b))      # covers it
        self.assertTrue(R.overlaps(R.Stall(0, 9.99, 10.0), b))       # ends exactly at t0
        self.assertFalse(R.overlaps(R.Stall(0, 9.98, 10.0), b))      # ends 10 ms before
        self.assertFalse(R.overlaps(R.Stall(0, 11.0001, 100.0), b))  # begins after


class Decide(unittest.TestCase):
    def test_a_long_stall_in_the_window_excuses(self):
        v = R.decide(1, output(WATCHDOG), probe((1, 100.010, 14.5), (0, 100.001, 2.0)), 1)
        self.assertTrue(v.excused, v.reasons)
        self.assertEqual(v.evidence, [(WATCHDOG, R.Stall(1, 100.010, 14.5))])
        self.assertIn("14.500 ms", R.evidence_text(*v.evidence[0]))
        self.assertIn("100.010 s on cpu 1", R.evidence_text(*v.evidence[0]))

    def test_the_stall_must_be_longer_than_the_bound(self):
        for ms in (12.9, 13.0):
            v = R.decide(1, output(WATCHDOG), probe((0, 100.005, ms)), 1)
            self.assertFalse(v.excused, ms)
            self.assertIn("longest stall in the window", v.reasons[0])
        self.assertTrue(R.decide(1, output(WATCHDOG), probe((0, 100.005, 13.001)), 1).excused)

    def test_the_stall_must_overlap_the_window(self):
        v = R.decide(1, output(WATCHDOG), probe((0, 99.0, 500.0), (0, 101.0, 500.0)), 1)
        self.assertFalse(v.excused)
        self.assertIn("no stall in the window", v.reasons[0])

    def test_every_failed_bound_needs_its_own_stall(self):
        other = R.Bound("overruns at most 1 %", 40.0, 52.0, 200.0, 204.0)
        v = R.decide(1, output(WATCHDOG, other), probe((0, 100.010, 14.5)), 1)
        self.assertFalse(v.excused)
        self.assertEqual(len(v.reasons), 1)
        self.assertIn("overruns", v.reasons[0])
        self.assertTrue(R.decide(1, output(WATCHDOG, other), probe((0, 100.010, 14.5), (1, 202.0, 41.0)), 1).excused)

    def test_a_cumulative_bound_takes_the_stalls_sum_on_one_cpu(self):
        # 400 unanswered states at 4 kHz against 89 ms: six stalls of 20 ms on cpu 1 add up to 120 ms
        lost = R.Bound("at most 3 % unanswered", 89.0, 100.0, 300.0, 303.6, True)
        six = [(1, 300.5 + 0.5 * i, 20.0) for i in range(6)]
        v = R.decide(1, output(lost), probe(*six), 1)
        self.assertTrue(v.excused, v.reasons)
        self.assertEqual(v.evidence[0][1].cpu, 1)
        self.assertAlmostEqual(v.evidence[0][1].ms, 120.0, places=6)
        self.assertIn("add up to 120.000 ms on cpu 1", R.evidence_text(*v.evidence[0]))
        # the same stalls split over two CPUs are not added: 60 ms each
        split = [(i % 2, 300.5 + 0.5 * i, 20.0) for i in range(6)]
        v = R.decide(1, output(lost), probe(*split), 1)
        self.assertFalse(v.excused)
        self.assertIn("add up to 60.000 ms on cpu", v.reasons[0])
        # clipped to the window: a stall that began 50 ms before it counts for its last 10 ms only
        v = R.decide(1, output(lost), probe((0, 299.95, 60.0), *[(0, 301.0 + 0.1 * i, 15.0) for i in range(5)]), 1)
        self.assertFalse(v.excused)
        self.assertIn("add up to 85.000 ms on cpu 0", v.reasons[0])
        # and a bound that is not cumulative still needs one stall longer than itself
        self.assertFalse(R.decide(1, output(lost._replace(cumulative=False)), probe(*six), 1).excused)
        # the line says so, and reads back
        self.assertEqual(R.parse_output([lost.line()])[0], [lost])
        self.assertNotIn("cumulative", WATCHDOG.line())

    def test_a_failed_check_that_is_not_a_bound_is_never_excused(self):
        lines = output(WATCHDOG, failed=2)  # one more failed check, without a bound
        v = R.decide(1, lines, probe((0, 100.0, 5000.0)), 1)
        self.assertFalse(v.excused)
        self.assertIn("1 of the 2 failed checks are not timing bounds", v.reasons[0])

    def test_no_summary_is_never_excused(self):
        # an exception, a crash or a timeout: the bound line alone is not enough
        lines = [WATCHDOG.line() + "\n", "Traceback (most recent call last):\n"]
        self.assertFalse(R.decide(1, lines, probe((0, 100.0, 5000.0)), 1).excused)
        self.assertFalse(R.decide(1, [], probe((0, 100.0, 5000.0)), 1).excused)

    def test_summary_and_bound_lines_must_agree(self):
        lines = [WATCHDOG.line() + "\n", R.summary_line(2, 2) + "\n"]
        self.assertFalse(R.decide(1, lines, probe((0, 100.0, 5000.0)), 1).excused)
        lines = output(WATCHDOG) + [R.BOUND_TAG + "{not json\n"]
        self.assertFalse(R.decide(1, lines, probe((0, 100.0, 5000.0)), 1).excused)
        self.assertFalse(R.decide(1, [R.summary_line(0, 0) + "\n"], probe((0, 100.0, 5000.0)), 1).excused)

    def test_only_the_first_attempt_and_only_a_failure(self):
        p = probe((0, 100.010, 14.5))
        self.assertTrue(R.decide(1, output(WATCHDOG), p, 1).excused)
        self.assertFalse(R.decide(1, output(WATCHDOG), p, 2).excused)
        self.assertFalse(R.decide(0, output(WATCHDOG), p, 1).excused)

    def test_no_probe_record_is_no_excuse(self):
        self.assertFalse(R.decide(1, output(WATCHDOG), None, 1).excused)

    def test_a_test_that_times_out_or_crashes(self):
        # ctest's timeout kills the test: no summary, whatever it printed before
        self.assertFalse(R.decide(-9, [WATCHDOG.line() + "\n"], probe((0, 100.0, 5000.0)), 1).excused)


class Files(unittest.TestCase):
    def test_probe_file_and_psi(self):
        with tempfile.TemporaryDirectory() as d:
            p = os.path.join(d, "stalls.txt")
            with open(p, "w") as f:
                f.write("probe policy=fifo priority=80 period_us=1000 threshold_us=1000 cpus=2 start=5.0 end=9.0 "
                        "wakeups=8000 max_late_ms=14.500 overflow=0\n"
                        "stall cpu=1 start=6.250000 ms=14.500\nstall cpu=0 start=7.000000 ms=1.200\n")
            pr = R.read_probe(p)
            self.assertEqual(pr.info["policy"], "fifo")
            self.assertEqual(pr.stalls, [R.Stall(1, 6.25, 14.5), R.Stall(0, 7.0, 1.2)])
            self.assertIn("2 wake-ups later than 1 ms", R.stall_summary(pr))
            self.assertIsNone(R.read_probe(os.path.join(d, "missing")))
            psi = os.path.join(d, "cpu")
            with open(psi, "w") as f:
                f.write("some avg10=0.00 avg60=0.00 avg300=0.00 total=1000\nfull avg10=0.00 avg60=0.00 avg300=0.00 total=0\n")
            self.assertEqual(R.read_psi(psi), {"some": 1000, "full": 0})
            self.assertIsNone(R.read_psi(os.path.join(d, "missing")))


class Checks(unittest.TestCase):
    def run_checks(self, body):
        log, buf = R.CheckLog(), io.StringIO()
        with contextlib.redirect_stdout(buf):
            body(log)
            status = log.finish_status()
        return status, buf.getvalue().splitlines()

    def test_a_failed_bound_prints_its_line_and_the_summary(self):
        status, lines = self.run_checks(lambda c: (
            c.check(True, "fine"),
            c.check(False, "late", bound=R.bound(13, 24, (100.024, 100.0))),
            c.check(False, "wrong value")))
        self.assertEqual(status, 1)
        bounds, summaries, _ = R.parse_output(lines)
        self.assertEqual(bounds, [R.Bound("late", 13.0, 24.0, 100.0, 100.024)])
        self.assertEqual(summaries, [{"failed": 2, "bounds": 1}])
        self.assertIn("FAIL wrong value", lines)

    def test_passing_and_empty(self):
        self.assertEqual(self.run_checks(lambda c: c.check(True, "fine"))[0], 0)
        self.assertEqual(self.run_checks(lambda c: None), (1, ["FAIL no check ran"]))


class ProbeBinary(unittest.TestCase):
    """stall_probe itself: a probe held up (SIGSTOP for 60 ms, the way a stall holds up a thread) records a
    late wake-up of every thread, at the missed deadline, and writes its file on SIGTERM."""

    def test_a_held_up_probe_records_the_stall(self):
        with tempfile.TemporaryDirectory() as d:
            out = os.path.join(d, "stalls.txt")
            p = subprocess.Popen([PROBE, "--out", out, "--priority", "80"], stdout=subprocess.PIPE, text=True)
            ready = p.stdout.readline()
            self.assertTrue(ready.startswith("ready policy="), ready)
            time.sleep(0.2)
            t_stop = time.monotonic()
            os.kill(p.pid, signal.SIGSTOP)
            time.sleep(0.06)
            os.kill(p.pid, signal.SIGCONT)
            t_cont = time.monotonic()
            time.sleep(0.2)
            p.send_signal(signal.SIGTERM)
            self.assertEqual(p.wait(10), 0)
            pr = R.read_probe(out)
        self.assertIsNotNone(pr)
        cpus = int(pr.info["cpus"])
        self.assertEqual(pr.info["policy"] == "fifo", ready.split()[1] == "policy=fifo")
        held = [s for s in pr.stalls if s.ms >= 50]
        self.assertEqual(len({s.cpu for s in held}), cpus, pr.stalls)
        for s in held:
            self.assertTrue(t_stop - 0.002 <= s.start <= t_cont, (s, t_stop, t_cont))  # a deadline missed while stopped
        self.assertGreater(int(pr.info["wakeups"]), cpus * 300)


class CheckPrograms(unittest.TestCase):
    """A Check program's timing bound (hdrac_ck_assert_bound) and its summary, from hdrac_check_main."""

    def run_suite(self, suite):
        fixture = os.environ.get("HDRAC_CHECK_BOUND_FIXTURE", os.path.join(os.path.dirname(PROBE), "check_bound_fixture"))
        r = subprocess.run([fixture], env=dict(os.environ, CK_RUN_SUITE=suite), capture_output=True, text=True, timeout=60)
        return r.returncode, (r.stdout + r.stderr).splitlines()

    def test_a_failed_bound(self):
        rc, lines = self.run_suite("bound")
        bounds, summaries, _ = R.parse_output(lines)
        self.assertEqual(rc, 1)
        self.assertEqual(len(bounds), 1, lines)
        self.assertEqual((bounds[0].check, bounds[0].bound_ms, bounds[0].value_ms), ('the "fault" came 25.5 ms late', 14.0, 25.5))
        self.assertAlmostEqual(bounds[0].t1 - bounds[0].t0, 0.0255, places=6)
        self.assertEqual(summaries, [{"failed": 1, "bounds": 1}])
        stall = (0, bounds[0].t0 + 0.001, 30.0)
        self.assertTrue(R.decide(rc, lines, probe(stall), 1).excused)

    def test_a_failed_assertion_is_no_bound(self):
        rc, lines = self.run_suite("plain")
        self.assertEqual(rc, 1)
        self.assertEqual(R.parse_output(lines)[:2], ([], [{"failed": 1, "bounds": 0}]))
        self.assertFalse(R.decide(rc, lines, probe((0, 0.0, 1e9)), 1).excused)

    def test_passing_prints_no_summary(self):
        rc, lines = self.run_suite("pass")
        self.assertEqual((rc, R.parse_output(lines)[:2]), (0, ([], [])))


FAKE_TEST = textwrap.dedent("""\
    import os, sys, time
    sys.path.insert(0, {here!r})
    import rtevidence as R
    n = 1
    if os.path.exists({count!r}):
        with open({count!r}) as f:
            n += int(f.read())
    with open({count!r}, "w") as f:
        f.write(str(n))
    c = R.CheckLog()
    t = time.monotonic()
    with open({window!r}, "w") as f:
        f.write("%.6f" % (t - 0.01))
    passes_on = int(sys.argv[1])
    c.check(n >= passes_on, "the fault came in time", bound=R.bound(20, 35, (t - 0.01, t)))
    if sys.argv[2] == "other":
        c.check(False, "the log replays")
    sys.exit(c.finish_status())
""")

# a stand-in for stall_probe: ready at once; on SIGTERM writes one stall of STALL_MS from the start of the
# fake test's window (the file it wrote), wherever the test's run fell on a busy machine
FAKE_PROBE = textwrap.dedent("""\
    #!{python}
    import signal, sys, time
    out = sys.argv[sys.argv.index("--out") + 1]
    t0 = time.monotonic()
    signal.pthread_sigmask(signal.SIG_BLOCK, [signal.SIGTERM])
    print("ready policy=fifo priority=80 cpus=1", flush=True)
    signal.sigwait([signal.SIGTERM])
    with open({window!r}) as f:
        start = float(f.read())
    with open(out, "w") as f:
        f.write("probe policy=fifo priority=80 threshold_us=1000 cpus=1 start=%.6f end=%.6f\\n" % (t0, time.monotonic()))
        if {stall_ms}:
            f.write("stall cpu=0 start=%.6f ms={stall_ms}\\n" % start)
""")


class Wrapper(unittest.TestCase):
    """rt-evidence itself: reruns only an excused failure, and at most once."""

    def run_wrapper(self, passes_on, stall_ms, other="none"):
        with tempfile.TemporaryDirectory() as d:
            count, window = os.path.join(d, "count"), os.path.join(d, "window")
            test = os.path.join(d, "fake_test.py")
            with open(test, "w") as f:
                f.write(FAKE_TEST.format(here=HERE, count=count, window=window))
            fake_probe = os.path.join(d, "probe")
            with open(fake_probe, "w") as f:
                f.write(FAKE_PROBE.format(python=sys.executable, stall_ms=stall_ms, window=window))
            os.chmod(fake_probe, 0o755)
            rep = os.path.join(d, "report.jsonl")
            r = subprocess.run([sys.executable, WRAPPER, "--probe", fake_probe, "--report", rep, "--name", "fake",
                                "--", sys.executable, test, str(passes_on), other],
                               capture_output=True, text=True, timeout=60)
            with open(count) as f:
                runs = int(f.read())
            records = []
            if os.path.exists(rep):
                with open(rep) as f:
                    records = [json.loads(line) for line in f]
            return r.returncode, runs, records, r.stdout + r.stderr

    def test_excused_then_passes(self):
        rc, runs, records, out = self.run_wrapper(passes_on=2, stall_ms=2000)
        self.assertEqual((rc, runs), (0, 2), out)
        self.assertEqual(len(records), 1, records)
        self.assertEqual(records[0]["rerun"], "passed")
        self.assertIn("the machine stalled 2000.000 ms", records[0]["excused"][0])
        self.assertIn("EXCUSED: 'the fault came in time': bound 20.000 ms, measured 35.000 ms", out)

    def test_at_most_one_rerun(self):
        rc, runs, records, out = self.run_wrapper(passes_on=99, stall_ms=2000)
        self.assertEqual((rc, runs), (1, 2), out)
        self.assertIn("attempt 2 failed: a test is run again at most once", out)
        self.assertEqual(records[0]["rerun"], "failed (exit 1)")

    def test_no_stall_no_rerun(self):
        rc, runs, records, out = self.run_wrapper(passes_on=2, stall_ms=0)
        self.assertEqual((rc, runs, records), (1, 1, []), out)
        self.assertIn("not excused: no stall longer than the bound", out)

    def test_short_stall_no_rerun(self):
        rc, runs, _, out = self.run_wrapper(passes_on=2, stall_ms=19.5)
        self.assertEqual((rc, runs), (1, 1), out)

    def test_non_timing_failure_no_rerun(self):
        rc, runs, records, out = self.run_wrapper(passes_on=2, stall_ms=2000, other="other")
        self.assertEqual((rc, runs, records), (1, 1, []), out)
        self.assertIn("1 of the 2 failed checks are not timing bounds", out)

    def test_passing_test_runs_once(self):
        rc, runs, records, out = self.run_wrapper(passes_on=1, stall_ms=2000)
        self.assertEqual((rc, runs, records), (0, 1, []), out)


if __name__ == "__main__":
    import unittest_main
    unittest_main.main()
