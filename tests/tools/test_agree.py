"""tools/hdrac agree on a golden log (example 2, HDRAC, 0.45 s of the PUMA 560): the torques the run applied,
open loop on ODE, MuJoCo, Pinocchio (the test venv) and RK4 of the model, each pair's state difference within
the bound docs/plant.md justifies; a bound that is exceeded fails the run, and bad input is one line."""
import ctypes
import json
import os
import subprocess
import sys
import unittest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
HDRAC = os.path.join(ROOT, "tools", "hdrac")
LOG = os.path.join(ROOT, "tests", "data", "example2-hdrac.lcmlog")

# state difference after each period, max over the run, relative to the largest |state| (docs/plant.md,
# measured 3.1e-15, 3.6e-15, 5.9e-16 and 4.9e-4): MuJoCo's RK4 and the two RK4 references integrate the same
# equations to fourth order, so they differ by rounding, which the open loop amplifies (a start 1e-6 rad off
# ends 3e-4 rad off after 1 s): 1e-10; ODE's first-order step is 4.9e-4 off all three: twice that
BOUNDS = {
    "mujoco-pinocchio": 1e-10,
    "mujoco-model": 1e-10,
    "pinocchio-model": 1e-10,
    "ode-mujoco": 1e-3,
    "ode-pinocchio": 1e-3,
    "ode-model": 1e-3,
    "ode-log": 0.0,   # the golden log is an ODE run: the same PlantN, open loop, replays it exactly
}


def run(*args):
    return subprocess.run([HDRAC, "agree", *args], capture_output=True, text=True, timeout=280)


class Agree(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        r = run(LOG, "--json")
        if r.returncode != 0:
            raise AssertionError(f"agree failed ({r.returncode}): {r.stderr}")
        cls.report = json.loads(r.stdout)
        print(json.dumps(cls.report["pairs"], indent=1), file=sys.stderr)

    def test_every_pair_within_its_bound(self):
        pairs = self.report["pairs"]
        self.assertEqual(self.report["periods"], 150)
        for pair, bound in BOUNDS.items():
            with self.subTest(pair=pair):
                self.assertLessEqual(pairs[pair]["state"], bound)

    def test_ode_is_separated_by_its_own_error(self):
        # ODE's difference to MuJoCo is its difference to either reference: the fourth-order three agree
        pairs = self.report["pairs"]
        d = pairs["ode-mujoco"]["state"]
        self.assertGreater(d, 1e3 * pairs["mujoco-pinocchio"]["state"])
        for ref in ("pinocchio", "model"):
            self.assertAlmostEqual(pairs[f"ode-{ref}"]["state"] / d, 1.0, delta=0.01)

    def test_ode_is_first_order(self):
        # halving the physics step halves ODE's difference; MuJoCo's stays at rounding
        d = {}
        for h in (0.00025, 0.000125):
            r = run(LOG, "--duration", "0.15", "--no-pinocchio", "--physics-step", str(h), "--json")
            self.assertEqual(r.returncode, 0, r.stderr)
            d[h] = json.loads(r.stdout)["pairs"]
        self.assertAlmostEqual(d[0.000125]["ode-model"]["state"] / d[0.00025]["ode-model"]["state"], 0.5, delta=0.05)
        self.assertLess(d[0.000125]["mujoco-model"]["state"], 1e-10)

    def test_ode_erp(self):
        # the plant's own ERP through the second entry point is the plant itself, to the bit
        r = run(LOG, "--duration", "0.15", "--no-pinocchio", "--ode-erp", "0.8", "--json")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(json.loads(r.stdout)["pairs"]["ode-ode_erp"]["state"], 0.0)
        r = run(LOG, "--duration", "0.03", "--no-pinocchio", "--ode-erp", "1.5")
        self.assertEqual(r.returncode, 2, r.stdout)
        self.assertIn("ERP must be within 0..1", r.stderr)

    def test_exceeded_bound_fails(self):
        r = run(LOG, "--duration", "0.06", "--no-pinocchio", "--bound", "ode-mujoco=1e-12")
        self.assertEqual(r.returncode, 1, r.stderr)
        self.assertIn("bound exceeded: ode-mujoco", r.stdout)
        r = run(LOG, "--duration", "0.06", "--no-pinocchio", "--bound", "ode-mujoco=1e-3")
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)

    def test_plant_c_api_refuses_bad_input(self):
        lib = ctypes.CDLL(os.path.join(os.environ.get("HDRAC_BUILD_DIR", os.path.join(ROOT, "build")), "lib",
                                       "libhdrac_plant_c.so"))
        D = ctypes.POINTER(ctypes.c_double)
        lib.hdrac_plant_open.restype = ctypes.c_void_p
        lib.hdrac_plant_open.argtypes = [ctypes.c_char_p, ctypes.c_char_p, ctypes.c_char_p, D, ctypes.c_double,
                                         ctypes.c_double, D, D, ctypes.c_char_p, ctypes.c_int]
        lib.hdrac_plant_step.argtypes = [ctypes.c_void_p, D]
        lib.hdrac_plant_dof.argtypes = [ctypes.c_void_p]
        lib.hdrac_plant_free.argtypes = [ctypes.c_void_p]
        g, z = (ctypes.c_double * 3)(0, 0, -9.81), (ctypes.c_double * 6)()
        urdf = os.path.join(ROOT, "robot", "puma560.urdf").encode()
        err = ctypes.create_string_buffer(256)
        for engine, step, text in ((b"bullet", 0.00025, "plant.engine must be ode or mujoco"),
                                   (b"mujoco", 0.0007, "must divide controller.period")):
            self.assertIsNone(lib.hdrac_plant_open(urdf, None, engine, g, 0.003, step, z, z, err, len(err)))
            self.assertIn(text, err.value.decode())
        self.assertIsNone(lib.hdrac_plant_open(b"/no/such.urdf", None, b"ode", g, 0.003, 0.00025, z, z, err, len(err)))
        self.assertIsNone(lib.hdrac_plant_open(urdf, None, None, g, 0.003, 0.00025, z, z, err, len(err)))
        h = lib.hdrac_plant_open(urdf, None, b"ode", g, 0.003, 0.00025, z, z, err, len(err))
        self.assertTrue(h, err.value)
        self.assertEqual(lib.hdrac_plant_dof(h), 6)
        self.assertEqual(lib.hdrac_plant_step(h, None), -1)
        self.assertEqual(lib.hdrac_plant_step(None, z), -1)
        self.assertEqual(lib.hdrac_plant_step(h, z), 0)
        lib.hdrac_plant_free(h)

    def test_bad_input_is_one_line(self):
        for args, text in ((["--bound", "ode=1"], "expected A-B=REL"),
                           (["--bound", "ode-nothing=1", "--no-pinocchio"], "no column 'nothing'")):
            r = run(LOG, "--duration", "0.03", *args)
            self.assertEqual(r.returncode, 2, r.stdout + r.stderr)
            self.assertIn(text, r.stderr)
            self.assertEqual(len(r.stderr.strip().splitlines()), 1, r.stderr)
        r = run(os.path.join(ROOT, "tests", "data", "no-such.lcmlog"))
        self.assertNotEqual(r.returncode, 0)
        self.assertEqual(len(r.stderr.strip().splitlines()), 1, r.stderr)


if __name__ == "__main__":
    sys.path.insert(0, os.path.join(ROOT, "tests", "support"))
    import unittest_main
    unittest_main.main()
