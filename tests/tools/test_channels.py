"""The channel names have one source, lcmtypes/channels.txt: the C++ header generated from it
(<build>/lcmtypes/hdrac/channels.hpp), the Python module that reads it (tools/hdrac_tools/channels.py) and the
channel table of docs/interfaces.md agree with it, and the names are the ones users rely on."""
import os
import re
import sys
import unittest

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BUILD = os.environ["HDRAC_BUILD_DIR"]
sys.path.insert(0, os.path.join(REPO, "tools"))
sys.path.insert(0, os.path.join(BUILD, "lcmtypes"))
from hdrac_tools import channels  # noqa: E402

# The public names, stated here once on purpose: renaming a channel must fail a test.
PUBLIC = {
    "HDRAC_STATE": "joint_state_t",
    "HDRAC_COMMAND": "joint_torque_t",
    "HDRAC_STATUS": "controller_status_t",
    "HDRAC_TARGET": "cartesian_target_t",
    "HDRAC_CONFIG": "config_t",
    "HDRAC_TIMING": "controller_timing_t",
    "HDRAC_PLANT_STATUS": "plant_status_t",
    "HDRAC_TRAJECTORY": "trajectory_t",
}


def read(path):
    with open(path) as f:
        return f.read()


class Channels(unittest.TestCase):
    def test_python_module(self):
        self.assertEqual(channels.TYPES, PUBLIC)
        self.assertEqual(channels.FAMILY, "HDRAC_")
        for name in PUBLIC:
            self.assertEqual(getattr(channels, name[len("HDRAC_"):]), name)
        self.assertEqual(channels.pattern(), "HDRAC_.*")
        self.assertEqual(channels.pattern("a.b_"), r"a\.b_HDRAC_.*")
        self.assertTrue(re.fullmatch(channels.pattern("P_"), "P_HDRAC_STATE"))
        self.assertFalse(re.fullmatch(channels.pattern("P_"), "HDRAC_STATE"))

    def test_cpp_header(self):
        hpp = read(os.path.join(BUILD, "lcmtypes", "hdrac", "channels.hpp"))
        table = dict(re.findall(r'\{"([A-Z_]+)", "([a-z_]+)"\}', hpp))
        self.assertEqual(table, PUBLIC)
        names = dict(re.findall(r'inline constexpr const char\* (k\w+) = "([^"]*)";', hpp))
        want = {"k" + "".join(w.capitalize() for w in n[len("HDRAC_"):].split("_")): n for n in PUBLIC}
        want.update(kFamily="HDRAC_", kFamilyRegex="HDRAC_.*")
        self.assertEqual(names, want)

    def test_types_exist(self):
        import hdrac
        for name, type_name in PUBLIC.items():
            self.assertTrue(os.path.isfile(os.path.join(REPO, "lcmtypes", type_name + ".lcm")), type_name)
            self.assertTrue(hasattr(hdrac, type_name), type_name)

    def test_documented(self):
        doc = read(os.path.join(REPO, "docs", "interfaces.md"))
        rows = dict(re.findall(r"^\| `(HDRAC_[A-Z_]+)` \| `([a-z_]+)` \|", doc, re.M))
        self.assertEqual(rows, PUBLIC)

    def test_bad_table_refused(self):
        bad = os.path.join(os.environ.get("HDRAC_TEST_OUT", "/tmp"), "channels-bad.txt")
        os.makedirs(os.path.dirname(bad), exist_ok=True)
        with open(bad, "w") as f:
            f.write("family HDRAC_\nOTHER_STATE joint_state_t\n")
        with self.assertRaises(ValueError):
            channels._read(bad)


if __name__ == "__main__":
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "support"))
    import unittest_main
    unittest_main.main()
