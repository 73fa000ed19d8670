"""tools/hdrac agree on the Panda (7 joints): two fresh 1.2 s lockstep runs on the ODE plant (panda-path and
panda-selfmotion, the daemons inside netns-run with a port of their own), their first second of torques open
loop on ODE, MuJoCo, Pinocchio (the test venv) and RK4 of the model, each pair's state difference within the
bound docs/plant.md justifies; and ODE's convergence (--ode-divisors 4,16,64): first order down to a step of
3.9 us, with nothing left at h = 0 but the second-order remainder."""
import json
import os
import subprocess
import sys
import tempfile
import unittest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
HDRAC = os.path.join(ROOT, "tools", "hdrac")
PORT = int(os.environ.get("HDRAC_TEST_PORT", "17791"))
URL = f"udpm://239.255.76.67:{PORT}?ttl=0"

# Measured over 333 periods (docs/plant.md, "The engines against Pinocchio"), state difference relative:
# MuJoCo - Pinocchio, MuJoCo - model, Pinocchio - model: 8.8e-13, 9.6e-13, 8.5e-14 (path), 1.4e-12, 8.2e-13,
# 5.7e-13 (self-motion): the same equations by RK4 on both sides, so rounding, which the open loop amplifies
# (a start 1e-6 rad off ends 1.7e-3 and 2.4e-3 rad off after 1 s): 1e-11, seven times the largest.
# ODE against each of them: 3.94e-3 (path), 0.538 (self-motion, whose start transient the open loop grows):
# ODE's first-order error, bounded at twice the measured figure as for the PUMA.
FOURTH_ORDER = ("mujoco-pinocchio", "mujoco-model", "pinocchio-model")
ODE_BOUND = {"panda-path": 8e-3, "panda-selfmotion": 1.1}


def agree(log, *args):
    r = subprocess.run([HDRAC, "agree", log, "--json", *args], capture_output=True, text=True, timeout=280)
    if r.returncode != 0:
        raise AssertionError(f"agree {log} failed ({r.returncode}): {r.stderr}")
    return json.loads(r.stdout)


class AgreePanda(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        d = tempfile.mkdtemp(prefix="agree-panda-", dir=os.environ.get("HDRAC_TEST_OUT"))
        cls.reports = {}
        for scenario in ODE_BOUND:
            log = os.path.join(d, f"{scenario}.lcmlog")
            r = subprocess.run([HDRAC, "launch", os.path.join(ROOT, "scenarios", f"{scenario}.yaml"), "--duration",
                                "1.2", "--log", log, "--lcm-url", URL, "-q"], capture_output=True, text=True, timeout=200)
            if r.returncode != 0:
                raise AssertionError(f"launch {scenario} failed ({r.returncode}): {r.stdout} {r.stderr}")
            cls.reports[scenario] = agree(log, "--ode-divisors", "4,16,64")
            rep = cls.reports[scenario]
            print(scenario, json.dumps({k: v["state"] for k, v in rep["pairs"].items()}), file=sys.stderr)
            print(scenario, json.dumps(rep["ode_convergence"]), file=sys.stderr)

    def test_every_pair_within_its_bound(self):
        for scenario, rep in self.reports.items():
            pairs = rep["pairs"]
            self.assertEqual(rep["periods"], 333)
            self.assertEqual(rep["urdf"], "robot/panda.urdf")
            for pair in FOURTH_ORDER:
                with self.subTest(scenario=scenario, pair=pair):
                    self.assertLessEqual(pairs[pair]["state"], 1e-11)
            for ref in ("mujoco", "pinocchio", "model"):
                with self.subTest(scenario=scenario, pair=f"ode-{ref}"):
                    self.assertLessEqual(pairs[f"ode-{ref}"]["state"], ODE_BOUND[scenario])
            # the golden-free log is an ODE run: the same PlantN, open loop, replays it exactly
            self.assertEqual(pairs["ode-log"]["state"], 0.0)

    def test_ode_is_separated_by_its_own_error(self):
        # ODE's difference to MuJoCo is its difference to either reference, and far above the fourth-order
        # pairs' (measured: 4e9 and 4e11 times)
        for scenario, rep in self.reports.items():
            pairs = rep["pairs"]
            d = pairs["ode-mujoco"]["state"]
            with self.subTest(scenario=scenario):
                self.assertGreater(d, 1e6 * max(pairs[p]["state"] for p in FOURTH_ORDER))
                for ref in ("pinocchio", "model"):
                    self.assertAlmostEqual(pairs[f"ode-{ref}"]["state"] / d, 1.0, delta=0.01)

    def test_ode_converges_at_first_order_with_no_floor(self):
        # measured orders 1.010, 1.002, 1.001 (path) and 1.043, 1.009, 1.002 (self-motion) between 0.25,
        # 0.0625, 0.015625 and 0.00390625 ms; the two finest extrapolated to h = 0 leave 7.0e-8 and 3.8e-5,
        # 1/860 and 1/210 of the finest step's difference: no error of the torque's hold or the joints'
        # model stays as the step shrinks, so 1e-6 is the first-order term's alone (a step of 65 ns and
        # 0.5 ns at this order)
        for scenario, rep in self.reports.items():
            c = rep["ode_convergence"]
            self.assertEqual(c["reference"], "pinocchio")
            self.assertEqual([r["divisor"] for r in c["steps"]], [1, 4, 16, 64])
            for r in c["steps"][1:]:
                with self.subTest(scenario=scenario, divisor=r["divisor"]):
                    self.assertLess(abs(r["order"] - 1.0), 0.05)
            finest = c["steps"][-1]["state"]
            self.assertGreater(finest, 1e-6)
            self.assertLess(c["first_order_extrapolation_state"], finest / 100)
            self.assertLess(c["target_step_s"], 1e-7)

    def test_bad_divisors_are_one_line(self):
        log = os.path.join(ROOT, "tests", "data", "example2-hdrac.lcmlog")
        for arg in ("4,x", "1,4", "16,4", "4,4", ""):
            r = subprocess.run([HDRAC, "agree", log, "--duration", "0.03", "--no-pinocchio", "--ode-divisors", arg],
                               capture_output=True, text=True, timeout=60)
            with self.subTest(arg=arg):
                self.assertEqual(r.returncode, 2, r.stdout + r.stderr)
                self.assertIn("--ode-divisors", r.stderr)
                self.assertEqual(len(r.stderr.strip().splitlines()), 1, r.stderr)


if __name__ == "__main__":
    sys.path.insert(0, os.path.join(ROOT, "tests", "support"))
    import unittest_main
    unittest_main.main()
