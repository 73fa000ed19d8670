"""tools/hdrac launch with fake daemons (fake_daemon.py) and the real loggers (hdrac-logger, and lcm-logger
with --logger lcm-logger); run inside netns-run with its own port ($HDRAC_TEST_PORT)."""
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
HDRAC = os.path.join(REPO, "tools", "hdrac")
sys.path.insert(0, os.path.join(REPO, "tools"))
from hdrac_tools import logread, metrics  # noqa: E402
from hdrac_tools import channels as CH  # noqa: E402

PORT = int(os.environ.get("HDRAC_TEST_PORT", "17790"))
URL = f"udpm://239.255.76.67:{PORT}?ttl=0"
FAKE = [sys.executable, os.path.join(HERE, "fake_daemon.py")]


class LogWitness(unittest.TestCase):
    """The launcher holds the log to account for the genuine messages it heard (those that carry their
    channel's type), never for garbage, which two receivers reassemble differently."""

    def setUp(self):
        import argparse
        from hdrac_tools import launch
        from hdrac_tools.paths import import_types
        self.types = import_types()
        self.launcher = launch.Launch(argparse.Namespace(quiet=True, logger="hdrac", channel_prefix=""))
        self.launcher.fingerprints = {ch: getattr(self.types, t)._get_packed_fingerprint()
                                      for ch, t in CH.TYPES.items()}
        self.launcher.counting = True
        self.launcher.state_channel, self.launcher.config_channel = CH.STATE, CH.CONFIG
        self.launcher.state_type, self.launcher.config_type = self.types.joint_state_t, self.types.config_t
        self.dir = tempfile.mkdtemp(prefix="hdrac-launch-witness-", dir=os.environ.get("HDRAC_TEST_OUT"))
        self.addCleanup(shutil.rmtree, self.dir, True)

    def write_log(self, events):
        import lcm
        path = os.path.join(self.dir, "w.lcmlog")
        log = lcm.EventLog(path, "w", overwrite=True)
        for i, (ch, data) in enumerate(events):
            log.write_event(i, ch, data)
        log.close()
        return path

    def test_garbage_the_log_lacks_is_no_loss_and_a_genuine_message_is(self):
        cmd = self.types.joint_torque_t()
        cmd.num_joints = 0
        genuine = [(CH.COMMAND, cmd.encode()) for _ in range(3)]
        garbage = [(CH.COMMAND, b"\x00" * 40), (CH.STATE, os.urandom(300)), ("NOT_OURS", cmd.encode())]
        for ch, data in genuine + garbage:
            self.launcher.on_message(ch, data)
        self.assertEqual(self.launcher.seen, {CH.COMMAND: 3})
        self.assertIsNone(self.launcher.missing_from_log(self.write_log(genuine)))
        lost = self.launcher.missing_from_log(self.write_log(genuine[:2] + garbage))
        self.assertRegex(lost or "", r"the log lacks 1 of the 3 genuine messages the launcher received "
                                     r"\(HDRAC_COMMAND 1\): hdrac-logger lost them")


class Launch(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.mkdtemp(prefix=f"hdrac-launch-{self._testMethodName}-",
                                    dir=os.environ.get("HDRAC_TEST_OUT"))
        self.scenario = os.path.join(self.dir, "fake.yaml")
        with open(self.scenario, "w") as f:
            f.write("name: fakescen\nduration: 0.6\ncontroller:\n  scheme: hdrac\n  period: 0.003\n")
        self.log = os.path.join(self.dir, "run.lcmlog")
        self.env = dict(os.environ, FAKE_RECORD_DIR=self.dir,
                        HDRAC_PLANT_BIN=" ".join(FAKE + ["plant"]),
                        HDRAC_CONTROLLER_BIN=" ".join(FAKE + ["controller"]))
        for k in list(self.env):
            if k.startswith("FAKE_") and k != "FAKE_RECORD_DIR":
                del self.env[k]

    def launch(self, *args, env=None, timeout=60):
        t0 = time.monotonic()
        r = subprocess.run([HDRAC, "launch", self.scenario, "--lcm-url", URL, "--log", self.log, *args],
                           capture_output=True, text=True, timeout=timeout, env=dict(self.env, **(env or {})))
        r.wall = time.monotonic() - t0
        return r

    def record(self, role):
        with open(os.path.join(self.dir, f"{role}.json")) as f:
            return json.load(f)

    def stopped_by(self, role):
        ev = [e for e in self.record(role)["events"] if e["what"] == "signal"]
        self.assertEqual(len(ev), 1, f"{role} was not stopped by a signal")
        return ev[0]

    def ended_itself(self, role):
        ev = [e for e in self.record(role)["events"] if e["what"] in ("done", "signal")]
        self.assertEqual([e["what"] for e in ev], ["done"], f"{role} did not end the run itself")
        return ev[0]

    def test_lockstep_run_for_the_duration_with_overrides(self):
        r = self.launch("--scheme", "darac", "--damping", "rho3", "--rate", "250", "--duration", "0.4",
                        "--set", "controller.kp=100")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("done: 0.400 s simulated", r.stderr)
        for role in ("plant", "controller"):
            argv = self.record(role)["argv"]
            self.assertEqual(argv[1:3], ["--config", self.scenario])
            sets = [argv[i + 1] for i, a in enumerate(argv) if a == "--set"]
            self.assertEqual(sets, ["controller.scheme=darac", "controller.damping=rho3",
                                    "controller.period=0.004", "duration=0.4", "plant.lockstep_max_rate=600.0",
                                    "controller.kp=100"])
            self.assertIn("--lockstep", argv)
            self.assertEqual(argv[argv.index("--lcm-url") + 1], URL)
        # The plant ends the run itself at the duration; then the controller is stopped.
        self.assertEqual(self.record("plant")["argv"][-2:], ["--duration", "0.4"])
        self.assertNotIn("--duration", self.record("controller")["argv"])
        self.assertEqual(self.stopped_by("controller")["sig"], signal.SIGTERM)
        self.assertLess(self.ended_itself("plant")["t"], self.stopped_by("controller")["t"])

        log = logread.read_log(self.log)
        utime = log.state["utime"]
        # States 0..100 (4 ms apart), the last one answered: the same count in every run.
        self.assertEqual(utime.tolist(), [4000 * k for k in range(101)])
        m = metrics.compute(log)
        self.assertEqual(m["state_seq_gaps"], 0)
        self.assertEqual(m["state_seq_missing"], 0)
        self.assertEqual(int(log.state["seq"][0]), 0)
        self.assertEqual(m["states_unanswered"], 0)
        self.assertEqual(len(log.status["utime"]), len(log.command["utime"]))
        self.assertEqual({c["source"] for c in log.configs}, {"plant", "controller"})
        self.assertTrue(set(log.counts) <= {CH.STATE, CH.COMMAND, CH.STATUS, CH.CONFIG})

    def test_channel_prefix_and_default_log_name(self):
        cwd = os.path.join(self.dir, "cwd")
        os.makedirs(cwd)
        r = subprocess.run([HDRAC, "launch", self.scenario, "--lcm-url", URL, "--channel-prefix", "T9_",
                            "--duration", "0.1", "--variant", "svd"], capture_output=True, text=True,
                           timeout=60, env=self.env, cwd=cwd)
        self.assertEqual(r.returncode, 0, r.stderr)
        path = os.path.join(cwd, "out", "fakescen-hdrac-svd.lcmlog")
        log = logread.read_log(path)
        self.assertEqual(log.prefix, "T9_")
        self.assertTrue(all(ch.startswith("T9_HDRAC_") for ch in log.counts), log.counts)
        self.assertEqual(int(log.state["utime"][-1]), 99000)  # the state nearest 0.1 s: round(0.1 / 0.003) = 33
        argv = self.record("plant")["argv"]
        self.assertEqual(argv[argv.index("--channel-prefix") + 1], "T9_")

    def test_a_dying_child_is_named_and_the_others_run_on_for_the_grace(self):
        r = self.launch("--duration", "30", "--grace", "1.5", env={"FAKE_CONTROLLER_DIE_AT": "0.2"})
        self.assertEqual(r.returncode, 1, r.stderr)
        self.assertIn("the controller (pid ", r.stderr)
        self.assertIn("exited with status 3", r.stderr)
        self.assertIn("failed: the controller exited with status 3", r.stderr)
        died = [e for e in self.record("controller")["events"] if e["what"] == "die"][0]
        plant_stop = self.stopped_by("plant")
        gap = plant_stop["t"] - died["t"]
        self.assertGreaterEqual(gap, 1.5)
        self.assertLess(gap, 4.0)
        # The plant's resends during the grace period reached the log.
        log = logread.read_log(self.log)
        m = metrics.compute(log)
        self.assertGreaterEqual(m["plant_flags"]["resend"], 5)
        self.assertLess(int(log.state["utime"][-1]), 300000)

    def test_the_plant_dying_stops_the_controller_too(self):
        r = self.launch("--duration", "30", "--grace", "0.2", env={"FAKE_PLANT_DIE_AT": "0.1"})
        self.assertEqual(r.returncode, 1)
        self.assertIn("failed: the plant exited with status 3", r.stderr)
        self.assertEqual(self.stopped_by("controller")["sig"], signal.SIGTERM)

    def test_sigint_stops_everything_cleanly(self):
        p = subprocess.Popen([HDRAC, "launch", self.scenario, "--lcm-url", URL, "--log", self.log,
                              "--duration", "100000"], env=self.env, stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline and not (os.path.exists(self.log) and os.path.getsize(self.log) > 20000):
            time.sleep(0.05)
        p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=20)
        self.assertEqual(p.returncode, 0, err)
        self.assertIn("stopped by SIGINT", err)
        for role in ("plant", "controller"):
            self.assertEqual(self.stopped_by(role)["sig"], signal.SIGTERM)
        log = logread.read_log(self.log)
        self.assertGreater(len(log.state["utime"]), 10)
        self.assertEqual(metrics.compute(log)["state_seq_gaps"], 0)

    def logger_of(self, launcher_pid, name="hdrac-logger", timeout=20):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            for pid in filter(str.isdigit, os.listdir("/proc")):
                try:
                    with open(f"/proc/{pid}/stat") as f:
                        stat = f.read()
                except OSError:
                    continue
                comm = stat[stat.index("(") + 1:stat.rindex(")")]
                ppid = int(stat[stat.rindex(")") + 2:].split()[1])
                if comm == name and ppid == launcher_pid:
                    return int(pid)
            time.sleep(0.01)
        self.fail(f"no {name} child of the launcher")

    def run_with_logger_paused(self, duration, pause_at_s=0.0, env=None, logger="hdrac"):
        """Pauses the logger once simulation time reaches pause_at_s, until the daemons have been stopped."""
        import lcm
        from hdrac_tools.paths import import_types
        state_t = import_types().joint_state_t
        lc = lcm.LCM(URL)
        sim = {"utime": -1}
        lc.subscribe(CH.STATE, lambda _c, d: sim.update(utime=state_t.decode(d).utime))
        p = subprocess.Popen([HDRAC, "launch", self.scenario, "--lcm-url", URL, "--log", self.log,
                              "--duration", str(duration), "--logger", logger], env=dict(self.env, **(env or {})),
                             stderr=subprocess.PIPE, text=True)
        logger = self.logger_of(p.pid, "hdrac-logger" if logger == "hdrac" else logger)
        deadline = time.monotonic() + 60
        while sim["utime"] < pause_at_s * 1e6 and time.monotonic() < deadline and p.poll() is None:
            lc.handle_timeout(5)
        os.kill(logger, signal.SIGSTOP)
        try:
            while time.monotonic() < deadline and not os.path.exists(os.path.join(self.dir, "controller.json")):
                time.sleep(0.05)
            time.sleep(0.5)
            self.assertIsNone(p.poll(), "the launcher stopped the logger before it had read its queue")
        finally:
            os.kill(logger, signal.SIGCONT)
        _, err = p.communicate(timeout=60)
        return p.returncode, err

    def test_the_logger_reads_everything_queued_before_it_is_stopped(self):
        # 50 periods a second; the logger is paused for the last three or four (a dozen messages).
        code, err = self.run_with_logger_paused(0.3, pause_at_s=0.291, env={"FAKE_CONTROLLER_TICK_S": "0.02"})
        self.assertEqual(code, 0, err)
        log = logread.read_log(self.log)
        m = metrics.compute(log)
        self.assertEqual(int(log.state["seq"][0]), 0)
        seq = log.state["seq"]
        gaps = [(int(seq[i]), int(seq[i + 1])) for i in range(len(seq) - 1) if seq[i + 1] - seq[i] > 1]
        self.assertEqual(gaps, [], err)
        self.assertGreaterEqual(int(log.state["utime"][-1]), 300000)
        self.assertLessEqual(m["states_unanswered"], 1)

    def test_messages_lcm_logger_lost_fail_the_run(self):
        # Paused from the start, lcm-logger meets a backlog of thousands of messages when it resumes and loses
        # most of them in LCM's queue of 30, silently: the launcher's own count finds out.
        code, err = self.run_with_logger_paused(3.0, env={"FAKE_CONTROLLER_TICK_S": "0.0002"}, logger="lcm-logger")
        self.assertEqual(code, 1, err)
        self.assertRegex(err, r"the log lacks \d+ of the \d+ genuine messages the launcher received \(HDRAC_COMMAND \d+"
                              r".*lcm-logger lost them")

    def test_hdrac_logger_paused_keeps_everything_or_says_what_the_kernel_dropped(self):
        # The same backlog: hdrac-logger's LCM queue takes it (exit 0, a complete log), unless the kernel's
        # socket buffer overflowed before it resumed, which the run must then report.
        code, err = self.run_with_logger_paused(3.0, env={"FAKE_CONTROLLER_TICK_S": "0.0002"})
        if code == 0:
            m = metrics.compute(logread.read_log(self.log))
            self.assertEqual((m["state_seq_gaps"], m["states_unanswered"]), (0, 0), err)
        else:
            self.assertRegex(err, r"the kernel dropped \d+ datagrams on the logger's socket|hdrac-logger dropped "
                                  r"\d+ messages \(.*socket [1-9]")
            self.assertNotIn("lost them", err)

    def test_lcm_logger_on_request(self):
        r = self.launch("--duration", "0.2", "--logger", "lcm-logger")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(int(logread.read_log(self.log).state["utime"][-1]), 201000 // 3000 * 3000)

    def test_realtime_runs_for_wall_seconds(self):
        r = self.launch("--realtime", "--duration", "0.8")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("--realtime", self.record("plant")["argv"])
        log = logread.read_log(self.log)
        span = (int(log.state["utime"][-1]) - int(log.state["utime"][0])) * 1e-6
        self.assertGreaterEqual(span, 0.8 - 0.006)  # the last state may be a period before the end
        self.assertLess(span, 1.5)
        self.ended_itself("plant")
        self.assertEqual(log.describe()["mode"], "realtime")

    def test_a_packet_that_is_no_state_does_not_stop_the_launcher(self):
        from hdrac_tools import launch
        run = launch.Launch(launch.parser().parse_args([self.scenario, "-q"]))
        run.state_type = launch.import_types().joint_state_t
        run.state_channel = CH.STATE
        run.on_message(CH.STATE, b"0123456789")  # 10 bytes: no joint_state_t
        run.on_message(CH.STATE, run.state_type._get_packed_fingerprint() + b"\0" * 4)  # its own, cut short
        self.assertEqual((run.states, run.decoder.undecodable, run.last_utime), (0, {CH.STATE: 2}, None))
        st = run.state_type()
        st.utime, st.num_joints = 3000, 0
        run.on_message(CH.STATE, st.encode())
        self.assertEqual((run.states, run.decoder.undecodable, run.last_utime), (1, {CH.STATE: 2}, 3000))

    def test_no_state_is_a_failure(self):
        r = self.launch("--startup-timeout", "1", env={"FAKE_PLANT_SILENT": "1"})
        self.assertEqual(r.returncode, 1)
        self.assertIn("no HDRAC_STATE within 1 s", r.stderr)
        self.assertLess(r.wall, 10)

    def test_missing_daemon(self):
        r = self.launch(env={"HDRAC_PLANT_BIN": os.path.join(self.dir, "no-such-plant")})
        self.assertEqual(r.returncode, 1)
        self.assertIn("no-such-plant is not built", r.stderr)
        self.assertFalse(os.path.exists(os.path.join(self.dir, "controller.json")))

    def test_bad_arguments(self):
        r = self.launch("--scheme", "pid")
        self.assertEqual(r.returncode, 2)
        self.assertIn("invalid choice: 'pid'", r.stderr)
        r = self.launch("--set", "nokey")
        self.assertEqual(r.returncode, 2)
        self.assertIn("expected KEY=VALUE", r.stderr)
        r = subprocess.run([HDRAC, "launch", os.path.join(self.dir, "none.yaml")], capture_output=True,
                           text=True, env=self.env)
        self.assertEqual(r.returncode, 2)
        self.assertIn("No such file", r.stderr)

    @unittest.skipUnless(shutil.which("unshare") and shutil.which("ip"), "needs unshare and ip")
    def test_no_multicast_route_is_explained(self):
        # A namespace of our own holding loopback and no route at all.
        r = subprocess.run(["unshare", "-rn", "sh", "-c", 'ip link set lo up && exec "$@"', "sh",
                            HDRAC, "launch", self.scenario, "--log", self.log],
                           capture_output=True, text=True, timeout=60, env=self.env)
        if "unshare failed" in r.stderr or "Operation not permitted" in r.stderr:
            self.skipTest(f"cannot make a network namespace here: {r.stderr.strip()}")
        self.assertEqual(r.returncode, 1, r.stderr)
        self.assertIn("no multicast route", r.stderr)
        self.assertIn("netns-run", r.stderr)
        self.assertFalse(os.path.exists(os.path.join(self.dir, "plant.json")))


if __name__ == "__main__":
    if os.environ.get("HDRAC_TEST_OUT"):  # a fresh output folder per run
        shutil.rmtree(os.environ["HDRAC_TEST_OUT"], ignore_errors=True)
        os.makedirs(os.environ["HDRAC_TEST_OUT"])
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "support"))
    import unittest_main
    unittest_main.main()
