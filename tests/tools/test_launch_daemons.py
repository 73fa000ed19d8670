"""tools/hdrac launch, metrics and plot with the real hdrac-plant and hdrac-controller (inside netns-run, own
port): flags reach the daemons' effective configuration, the log is complete under a channel prefix, the
metrics window ends at the requested duration, Ctrl-C ends a run cleanly, real-time logs get the timing
figure."""
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import unittest

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
HDRAC = os.path.join(REPO, "tools", "hdrac")
sys.path.insert(0, os.path.join(REPO, "tools"))
from hdrac_tools import logread, metrics, paths  # noqa: E402
from hdrac_tools import channels as CH  # noqa: E402

PORT = int(os.environ.get("HDRAC_TEST_PORT", "17792"))
URL = f"udpm://239.255.76.67:{PORT}?ttl=0"
SCENARIO = os.path.join(REPO, "scenarios", "example2.yaml")
ENV = {k: v for k, v in os.environ.items() if k not in ("HDRAC_PLANT_BIN", "HDRAC_CONTROLLER_BIN")}


class LaunchDaemons(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.mkdtemp(prefix=f"{self._testMethodName}-", dir=os.environ.get("HDRAC_TEST_OUT"))
        self.log = os.path.join(self.dir, "run.lcmlog")

    def launch(self, *flags):
        return subprocess.run([HDRAC, "launch", SCENARIO, "--lcm-url", URL, "--log", self.log, *flags],
                              capture_output=True, text=True, timeout=300, env=ENV)

    def test_lockstep_with_prefix_and_overrides(self):
        r = self.launch("--scheme", "darac", "--damping", "rho3", "--duration", "0.6", "--channel-prefix", "TT_")
        self.assertEqual(r.returncode, 0, r.stderr)
        log = logread.read_log(self.log)
        self.assertEqual(log.prefix, "TT_")
        self.assertTrue(all(ch.startswith("TT_HDRAC_") for ch in log.counts), log.counts)
        ctl = log.config("controller")
        self.assertEqual((ctl["controller"]["scheme"], ctl["controller"]["damping"], ctl["duration"]),
                         ("darac", "rho3", 0.6))
        self.assertEqual(log.config("plant")["controller"]["scheme"], "darac")
        m = metrics.compute(log)
        self.assertEqual((m["scheme"], m["damping"], m["mode"]), ("darac", "rho3", "lockstep"))
        self.assertEqual(m["window_s"][1], 0.6)
        self.assertGreaterEqual(m["log_end_s"], 0.6)
        self.assertEqual(m["state_seq_gaps"], 0)
        self.assertEqual(m["states_unanswered"], 0)
        self.assertEqual(m["rejected"], 0)
        self.assertEqual(m["plant_flags"]["resend"], 0)
        self.assertEqual(int(log.state["utime"][0]), 0)
        self.assertEqual(int(log.state["seq"][-1]) + 1, len(log.state["seq"]))
        # A lockstep state every 3 ms of simulation time.
        self.assertEqual(set((log.state["utime"][1:] - log.state["utime"][:-1]).tolist()), {3000})
        out = os.path.join(self.dir, "plots")
        p = subprocess.run([HDRAC, "plot", self.log, "-o", out], capture_output=True, text=True, timeout=300)
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertEqual(sorted(os.listdir(out)), sorted(["xy_path.png", "position_error.png", "wrist_joints.png",
                                                          "singularity.png", "torques.png", "limits.png"]))

    def test_print_config_is_what_the_log_carries(self):
        sets = ["--set", "controller.kd=20", "--set", "duration=0.3"]
        cfg = {}
        for d in ("controller", "plant"):
            r = subprocess.run([paths.build_program(f"hdrac-{d}"), "--config", SCENARIO, *sets, "--print-config"],
                               capture_output=True, text=True, timeout=60)
            self.assertEqual(r.returncode, 0, r.stderr)
            cfg[d] = r.stdout.strip()
        self.assertEqual(cfg["controller"], cfg["plant"])
        self.assertEqual((json.loads(cfg["plant"])["controller"]["kd"], json.loads(cfg["plant"])["duration"]), (20, 0.3))
        r = self.launch("--set", "controller.kd=20", "--duration", "0.3", "--lockstep-rate", "0")  # 0: the default
        self.assertEqual(r.returncode, 0, r.stderr)
        log = logread.read_log(self.log)
        logged = {}
        for c in log.configs:  # the first of each source, at utime 0 (the controller adds its hold posture later)
            logged.setdefault(c["source"], c["text"])
        self.assertEqual(json.loads(logged["controller"]), json.loads(cfg["controller"]))
        self.assertEqual(logged["plant"], logged["controller"])
        r = subprocess.run([paths.build_program("hdrac-replay"), self.log, "--print-config"], capture_output=True,
                           text=True, timeout=60)
        self.assertEqual((r.returncode, json.loads(r.stdout)), (0, json.loads(cfg["controller"])), r.stderr)
        # a configuration a daemon refuses: one line, exit 2, before anything starts
        r = subprocess.run([paths.build_program("hdrac-plant"), "--config", SCENARIO, "--set", "plant.physics_step=0.0007",
                            "--print-config"], capture_output=True, text=True, timeout=60)
        self.assertEqual((r.returncode, r.stdout, r.stderr.count("\n")), (2, "", 1), r.stderr)
        r = self.launch("--set", "plant.physics_step=0.0007")
        self.assertEqual(r.returncode, 2, r.stderr)
        self.assertIn("physics_step", r.stderr)

    def test_ctrl_c(self):
        p = subprocess.Popen([HDRAC, "launch", SCENARIO, "--lcm-url", URL, "--log", self.log, "--duration", "100000"],
                             stderr=subprocess.PIPE, text=True, env=ENV)
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not (os.path.exists(self.log) and os.path.getsize(self.log) > 200000):
            time.sleep(0.05)
        p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=60)
        self.assertEqual(p.returncode, 0, err)
        self.assertIn("stopped by SIGINT", err)
        m = metrics.compute(logread.read_log(self.log))
        self.assertEqual(m["state_seq_gaps"], 0)
        self.assertLessEqual(m["states_unanswered"], 1)
        self.assertGreater(m["messages"][CH.STATE], 100)

    def test_realtime_1khz(self):
        r = self.launch("--realtime", "--rate", "1000", "--duration", "1.5")
        self.assertEqual(r.returncode, 0, r.stderr)
        log = logread.read_log(self.log)
        m = metrics.compute(log)
        self.assertEqual(m["mode"], "realtime")
        self.assertEqual(log.config("controller")["controller"]["period"], 0.001)
        self.assertEqual(m["state_seq_gaps"], 0)
        span = (int(log.state["utime"][-1]) - int(log.state["utime"][0])) * 1e-6
        self.assertGreater(span, 1.45)
        self.assertLess(span, 3.0)
        out = os.path.join(self.dir, "plots")
        p = subprocess.run([HDRAC, "plot", self.log, "-o", out], capture_output=True, text=True, timeout=300)
        self.assertEqual(p.returncode, 0, p.stderr)
        self.assertIn("timing.png", os.listdir(out))


if __name__ == "__main__":
    if os.environ.get("HDRAC_TEST_OUT"):
        shutil.rmtree(os.environ["HDRAC_TEST_OUT"], ignore_errors=True)
        os.makedirs(os.environ["HDRAC_TEST_OUT"])
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "support"))
    import unittest_main
    unittest_main.main()
