"""tools/hdrac agree on runs with a payload (plant.mismatch.payload): two fresh 1.2 s lockstep runs on the ODE
plant (example 2 with 2 kg, panda-path with 1 kg at the tool point; the daemons inside netns-run with a port
of their own), their first second of torques open loop on ODE and MuJoCo carrying the payload, Pinocchio with
the point mass added to its own model and RK4 of the model with it merged. The payload is in every column:
ODE replays its own log exactly (without the payload the same log's ODE - log was 1.12 relative), and the
fourth-order pairs agree to rounding."""
import json
import os
import subprocess
import sys
import tempfile
import unittest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
HDRAC = os.path.join(ROOT, "tools", "hdrac")
PORT = int(os.environ.get("HDRAC_TEST_PORT", "17793"))
URL = f"udpm://239.255.76.67:{PORT}?ttl=0"

# Measured over 333 periods (docs/plant.md, "The engines against Pinocchio"), state difference relative:
# MuJoCo - Pinocchio, MuJoCo - model, Pinocchio - model 6.9e-14, 6.6e-14, 4.1e-15 (example 2, 2 kg) and 1.7e-12,
# 1.7e-12, 4.1e-14 (panda-path, 1 kg): rounding, as without a payload (bound 1e-11, as there); ODE against each
# 1.33e-3 and 7.9e-3, bounded at twice that.
RUNS = {"example2": (2.0, 2.7e-3), "panda-path": (1.0, 1.6e-2)}
FOURTH_ORDER = ("mujoco-pinocchio", "mujoco-model", "pinocchio-model")


def agree(log, *args, check=True):
    r = subprocess.run([HDRAC, "agree", log, *args], capture_output=True, text=True, timeout=280)
    if check and r.returncode != 0:
        raise AssertionError(f"agree {log} failed ({r.returncode}): {r.stderr}")
    return r


class AgreePayload(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        d = tempfile.mkdtemp(prefix="agree-payload-", dir=os.environ.get("HDRAC_TEST_OUT"))
        cls.logs, cls.reports = {}, {}
        for scenario, (kg, _) in RUNS.items():
            log = cls.logs[scenario] = os.path.join(d, f"{scenario}-payload.lcmlog")
            r = subprocess.run([HDRAC, "launch", os.path.join(ROOT, "scenarios", f"{scenario}.yaml"), "--duration",
                                "1.2", "--set", f"plant.mismatch.payload={kg}", "--log", log, "--lcm-url", URL, "-q"],
                               capture_output=True, text=True, timeout=200)
            if r.returncode != 0:
                raise AssertionError(f"launch {scenario} failed ({r.returncode}): {r.stdout} {r.stderr}")
            cls.reports[scenario] = rep = json.loads(agree(log, "--json").stdout)
            print(scenario, json.dumps({k: v["state"] for k, v in rep["pairs"].items()}), file=sys.stderr)

    def test_payload_in_every_column(self):
        for scenario, rep in self.reports.items():
            kg = RUNS[scenario][0]
            with self.subTest(scenario=scenario):
                self.assertEqual(rep["periods"], 333)
                self.assertEqual(rep["payload_kg"], kg)
                self.assertEqual(rep["log_mismatch"], [])
                self.assertIn(f"{kg:g} kg", rep["engines"]["pinocchio"])
                self.assertIn(f"{kg:g} kg", rep["engines"]["model"])
                # the ODE plant open loop with the payload is the run's own plant: its log to the bit
                self.assertEqual(rep["pairs"]["ode-log"]["state"], 0.0)

    def test_every_pair_within_its_bound(self):
        for scenario, rep in self.reports.items():
            pairs = rep["pairs"]
            for pair in FOURTH_ORDER:
                with self.subTest(scenario=scenario, pair=pair):
                    self.assertLessEqual(pairs[pair]["state"], 1e-11)
            for ref in ("mujoco", "pinocchio", "model"):
                with self.subTest(scenario=scenario, pair=f"ode-{ref}"):
                    self.assertLessEqual(pairs[f"ode-{ref}"]["state"], RUNS[scenario][1])
                    # ODE's first-order error separates it, the same against each
                    self.assertAlmostEqual(pairs[f"ode-{ref}"]["state"] / pairs["ode-mujoco"]["state"], 1.0,
                                           delta=0.01)
                    self.assertGreater(pairs[f"ode-{ref}"]["state"], 1e6 * max(pairs[p]["state"] for p in FOURTH_ORDER))

    def test_ode_erp_with_a_payload_is_refused(self):
        r = agree(self.logs["example2"], "--ode-erp", "0.5", "--no-pinocchio", check=False)
        self.assertNotEqual(r.returncode, 0)
        self.assertIn("--ode-erp: not with a payload", r.stderr)
        self.assertEqual(len(r.stderr.strip().splitlines()), 1, r.stderr)


if __name__ == "__main__":
    unittest.main(verbosity=2)
