"""The configuration schema (--print-schema): the same from every program that prints it, names every key
--print-config prints, gives the launcher its choices, and every key is in scenarios/README.md's key table
(and every key of that table in the schema)."""
import glob
import json
import os
import re
import subprocess
import sys
import unittest

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(REPO, "tools"))
from hdrac_tools import launch, paths, schema  # noqa: E402


def run(*argv):
    r = subprocess.run(argv, capture_output=True, text=True, timeout=60)
    if r.returncode != 0:
        raise AssertionError(f"{argv}: {r.returncode} {r.stderr}")
    return r.stdout


def leaf_keys(j, path=""):
    if not isinstance(j, dict):
        return {path}
    return set().union(*(leaf_keys(v, f"{path}.{k}" if path else k) for k, v in j.items()))


class Schema(unittest.TestCase):
    def test_every_program_prints_the_same_schema(self):
        texts = {p: run(paths.build_program(p), "--print-schema") for p in ("hdrac-controller", "hdrac-plant", "hdrac-replay")}
        self.assertEqual(len(set(texts.values())), 1, texts.keys())
        fields = json.loads(texts["hdrac-controller"])["fields"]
        self.assertEqual([f["key"] for f in fields], list(schema.fields()))
        self.assertGreater(len(fields), 60)
        for f in fields:
            self.assertTrue(f["help"], f["key"])
            if f["type"] == "choice" and not f.get("required"):
                self.assertIn(f["default"], f["names"], f["key"])

    def test_schema_names_every_printed_key(self):
        keys = set(schema.fields())
        printed = set()
        for sc in sorted(glob.glob(os.path.join(REPO, "scenarios", "*.yaml"))):
            out = run(paths.build_program("hdrac-controller"), "--config", sc, "--set", "controller.hold_q456=[0, 0, 1]",
                      "--print-config")
            printed |= leaf_keys(json.loads(out))
        self.assertFalse(printed - keys, "printed keys the schema lacks")
        for k in ("trajectory.points", "trajectory.samples", "robot.urdf", "controller.hold_q456"):
            self.assertIn(k, printed)

    def test_launcher_choices_come_from_the_schema(self):
        actions = {a.dest: a for a in launch.parser()._actions}
        for dest, key in (("scheme", "controller.scheme"), ("variant", "controller.variant"), ("task", "controller.task"),
                          ("damping", "controller.damping"), ("engine", "plant.engine")):
            self.assertEqual(tuple(actions[dest].choices), tuple(schema.fields()[key]["names"]))
        self.assertEqual(schema.names("controller.scheme"), ("rac", "darac", "drrac", "hdrac"))

    def test_readme_key_table_is_the_schema(self):
        with open(os.path.join(REPO, "scenarios", "README.md"), encoding="utf-8") as f:
            lines = f.read().splitlines()
        start = lines.index("| key | meaning | default |")
        documented = set()
        for line in lines[start + 2:]:
            if not line.startswith("|"):
                break
            last = ""
            for name in re.findall(r"`([^`]+)`", line.split("|")[1]):
                if name.startswith("."):  # `trajectory.center`, `.radius`: the block of the name before
                    name = last.rsplit(".", 1)[0] + name
                documented.add(name)
                last = name
        keys = set(schema.fields())
        unknown = [d for d in documented if d not in keys and not any(k.startswith(d + ".") for k in keys)]
        self.assertFalse(unknown, "scenarios/README.md documents keys (or blocks) the schema lacks")
        missing = [k for k in keys if not any(k == d or k.startswith(d + ".") for d in documented)]
        self.assertFalse(missing, "keys of the schema scenarios/README.md does not document")


if __name__ == "__main__":
    unittest.main(verbosity=2)
