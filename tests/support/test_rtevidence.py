"""The rule of tests/rt-evidence on synthetic inputs: a failed bound holds when its value is within the
bound plus the machine's stall time in its window (the union over CPUs, clipped to the window); a failed
check that is not a bound always fails; one run, never two (the wrapper run on a fake test and a fake
probe); and CheckLog's output (what the tests print)."""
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
    def test_the_stalls_in_the_window_add_to_the_bound(self):
        # 24 ms against 13 ms: an 11 ms stall in the window is enough, 10.9 ms is not
        v = R.decide(1, output(WATCHDOG), probe((1, 100.010, 11.0)))
        self.assertTrue(v.held, v.reasons)
        self.assertEqual(len(v.evidence), 1)
        self.assertAlmostEqual(v.evidence[0][1], 11.0, places=6)
        self.assertIn("machine's 11.000 ms of stalls in the window (24.000 ms)", R.evidence_text(*v.evidence[0]))
        v = R.decide(1, output(WATCHDOG), probe((1, 100.010, 10.9)))
        self.assertFalse(v.held)
        self.assertIn("stalled 10.900 ms in the window, so the bound allows 23.900 ms", v.reasons[0])

    def test_only_the_part_inside_the_window_counts(self):
        # the window is 100.000..100.024 s: a 500 ms stall ending 10 ms into it counts 10 ms
        v = R.decide(1, output(WATCHDOG), probe((0, 99.51, 500.0)))
        self.assertFalse(v.held)
        self.assertIn("stalled 10.000 ms", v.reasons[0])
        # one that covers the window counts the window's 24 ms: the value can be no larger than that
        self.assertTrue(R.decide(1, output(WATCHDOG), probe((0, 99.0, 5000.0))).held)
        v = R.decide(1, output(WATCHDOG), probe((0, 99.0, 500.0), (0, 101.0, 500.0)))
        self.assertFalse(v.held)
        self.assertIn("stalled 0.000 ms", v.reasons[0])
        self.assertIn("no stall within 0.1 s of it", v.reasons[0])

    def test_stalls_count_once_per_moment_over_all_cpus(self):
        # 400 unanswered states at 4 kHz (100 ms) against 89 ms
        lost = R.Bound("at most 3 % unanswered", 89.0, 100.0, 300.0, 303.6)
        # the same 6 ms on both CPUs at once is 6 ms, not 12
        self.assertAlmostEqual(R.stalled_ms(lost, [R.Stall(0, 301.0, 6.0), R.Stall(1, 301.0, 6.0)]), 6.0, places=6)
        self.assertFalse(R.decide(1, output(lost), probe((0, 301.0, 6.0), (1, 301.0, 6.0))).held)
        # overlapping on two CPUs: the union, 301.000..301.009
        self.assertAlmostEqual(R.stalled_ms(lost, [R.Stall(0, 301.0, 6.0), R.Stall(1, 301.004, 5.0)]), 9.0, places=6)
        # one after the other on two CPUs: both count (the controller's CPU, then the plant's)
        v = R.decide(1, output(lost), probe((0, 301.0, 6.0), (1, 302.0, 5.0)))
        self.assertTrue(v.held, v.reasons)
        self.assertAlmostEqual(v.evidence[0][1], 11.0, places=6)
        # a stall inside another adds nothing
        self.assertAlmostEqual(R.stalled_ms(lost, [R.Stall(0, 301.0, 20.0), R.Stall(1, 301.005, 2.0)]), 20.0, places=6)

    def test_every_failed_bound_is_judged_in_its_own_window(self):
        other = R.Bound("overruns at most 1 %", 40.0, 52.0, 200.0, 204.0)
        v = R.decide(1, output(WATCHDOG, other), probe((0, 100.010, 14.5)))
        self.assertFalse(v.held)
        self.assertEqual(len(v.reasons), 1)
        self.assertIn("overruns", v.reasons[0])
        self.assertEqual(len(v.evidence), 1)
        self.assertTrue(R.decide(1, output(WATCHDOG, other), probe((0, 100.010, 14.5), (1, 202.0, 12.0))).held)

    def test_a_failed_check_that_is_not_a_bound_always_fails(self):
        lines = output(WATCHDOG, failed=2)  # one more failed check, without a bound
        v = R.decide(1, lines, probe((0, 100.0, 5000.0)))
        self.assertFalse(v.held)
        self.assertIn("1 of the 2 failed checks are not timing bounds", v.reasons[0])

    def test_no_summary_always_fails(self):
        # an exception, a crash or a timeout: the bound line alone is not enough
        lines = [WATCHDOG.line() + "\n", "Traceback (most recent call last):\n"]
        self.assertFalse(R.decide(1, lines, probe((0, 100.0, 5000.0))).held)
        self.assertFalse(R.decide(1, [], probe((0, 100.0, 5000.0))).held)

    def test_summary_and_bound_lines_must_agree(self):
        lines = [WATCHDOG.line() + "\n", R.summary_line(2, 2) + "\n"]
        self.assertFalse(R.decide(1, lines, probe((0, 100.0, 5000.0))).held)
        lines = output(WATCHDOG) + [R.BOUND_TAG + "{not json\n"]
        self.assertFalse(R.decide(1, lines, probe((0, 100.0, 5000.0))).held)
        self.assertFalse(R.decide(1, [R.summary_line(0, 0) + "\n"], probe((0, 100.0, 5000.0))).held)

    def test_only_a_failure(self):
        self.assertFalse(R.decide(0, output(WATCHDOG), probe((0, 100.010, 14.5))).held)

    def test_no_probe_record_always_fails(self):
        self.assertFalse(R.decide(1, output(WATCHDOG), None).held)

    def test_a_test_that_times_out_or_crashes(self):
        # ctest's timeout kills the test: no summary, whatever it printed before
        self.assertFalse(R.decide(-9, [WATCHDOG.line() + "\n"], probe((0, 100.0, 5000.0))).held)

    def test_the_line_reads_back(self):
        self.assertEqual(R.parse_output([WATCHDOG.line()])[0], [WATCHDOG])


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
        stall = (0, bounds[0].t0 - 0.001, 30.0)  # covers the 25.5 ms window: allows 14 + 25.5 ms
        self.assertTrue(R.decide(rc, lines, probe(stall)).held)
        self.assertFalse(R.decide(rc, lines, probe((0, bounds[0].t0, 11.0))).held)

    def test_a_failed_assertion_is_no_bound(self):
        rc, lines = self.run_suite("plain")
        self.assertEqual(rc, 1)
        self.assertEqual(R.parse_output(lines)[:2], ([], [{"failed": 1, "bounds": 0}]))
        self.assertFalse(R.decide(rc, lines, probe((0, 0.0, 1e9))).held)

    def test_passing_prints_no_summary(self):
        rc, lines = self.run_suite("pass")
        self.assertEqual((rc, R.parse_output(lines)[:2]), (0, ([], [])))


class UnittestPrograms(unittest.TestCase):
    """A unittest program's timing bound (unittest_main.timing_bound) and its summary."""

    def run_program(self, timed, behaviour):
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "prog.py")
            with open(path, "w") as f:
                f.write(textwrap.dedent(f"""\
                    import sys, unittest
                    sys.path.insert(0, {os.path.dirname(os.path.abspath(R.__file__))!r})
                    import rtevidence as R, unittest_main
                    TIMED, BEHAVIOUR = sys.argv.pop(1), sys.argv.pop(1)
                    class T(unittest.TestCase):
                        def test_timed(self):
                            unittest_main.timing_bound(TIMED != "late", "the view costs no periods",
                                                       R.bound(24, 36, (100.0, 104.0)))
                        def test_behaviour(self):
                            self.assertNotEqual(BEHAVIOUR, "broken")
                    unittest_main.main()
                    """))
            r = subprocess.run([sys.executable, path, timed, behaviour], capture_output=True, text=True, timeout=60)
        return r.returncode, (r.stdout + r.stderr).splitlines()

    def test_a_failed_bound_alone_is_judged_by_the_stalls(self):
        rc, lines = self.run_program("late", "sound")
        bounds, summaries, _ = R.parse_output(lines)
        self.assertEqual(rc, 1)
        self.assertEqual(bounds, [R.Bound("the view costs no periods", 24.0, 36.0, 100.0, 104.0)])
        self.assertEqual(summaries, [{"failed": 1, "bounds": 1}])
        self.assertTrue(R.decide(rc, lines, probe((0, 101.0, 12.0))).held)
        self.assertFalse(R.decide(rc, lines, probe((0, 101.0, 11.0))).held)

    def test_a_failed_assertion_beside_it_always_fails(self):
        rc, lines = self.run_program("late", "broken")
        self.assertEqual(rc, 1)
        self.assertEqual(R.parse_output(lines)[1], [{"failed": 2, "bounds": 1}])
        self.assertFalse(R.decide(rc, lines, probe((0, 100.0, 1e6))).held)

    def test_passing_prints_no_summary(self):
        rc, lines = self.run_program("ontime", "sound")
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
    c.check(n >= passes_on, "the fault came in time", bound=R.bound(20, 25, (t - 0.01, t)))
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
    """rt-evidence itself: one run, judged with the machine's stalls; never a second."""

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

    # the fake test fails "the fault came in time" with 25 ms against 20 ms, in a 10 ms window

    def test_held_with_the_stalls_added(self):
        rc, runs, records, out = self.run_wrapper(passes_on=2, stall_ms=2000)  # covers the window: 20 + 10 ms
        self.assertEqual((rc, runs), (0, 1), out)
        self.assertEqual(len(records), 1, records)
        self.assertEqual(records[0]["test"], "fake")
        self.assertIn("machine's 10.000 ms of stalls in the window (30.000 ms)", records[0]["held"][0])
        self.assertIn("HELD WITH THE MACHINE'S STALLS: 'the fault came in time': bound 20.000 ms, measured 25.000 ms", out)

    def test_a_short_stall_is_not_enough(self):
        rc, runs, records, out = self.run_wrapper(passes_on=2, stall_ms=4)
        self.assertEqual((rc, runs, records), (1, 1, []), out)
        self.assertIn("stalled 4.000 ms in the window, so the bound allows 24.000 ms", out)

    def test_no_stall_fails_and_runs_once(self):
        rc, runs, records, out = self.run_wrapper(passes_on=2, stall_ms=0)
        self.assertEqual((rc, runs, records), (1, 1, []), out)
        self.assertIn("FAILED: 'the fault came in time'", out)

    def test_non_timing_failure_fails(self):
        rc, runs, records, out = self.run_wrapper(passes_on=2, stall_ms=2000, other="other")
        self.assertEqual((rc, runs, records), (1, 1, []), out)
        self.assertIn("1 of the 2 failed checks are not timing bounds", out)

    def test_passing_test_runs_once(self):
        rc, runs, records, out = self.run_wrapper(passes_on=1, stall_ms=2000)
        self.assertEqual((rc, runs, records), (0, 1, []), out)


if __name__ == "__main__":
    import unittest_main
    unittest_main.main()
