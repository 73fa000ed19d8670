"""tools/hdrac itself: usage, errors, and the replay/bench/spy dispatch (with stand-in programs)."""
import os
import shutil
import stat
import subprocess
import sys
import tempfile
import unittest

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
HDRAC = os.path.join(REPO, "tools", "hdrac")
sys.path.insert(0, os.path.join(REPO, "tools"))


def run(*args, env=None, cwd=None):
    return subprocess.run([HDRAC, *args], capture_output=True, text=True, timeout=60,
                          env=dict(os.environ, **(env or {})), cwd=cwd)


def script(path, body):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w") as f:
        f.write("#!/bin/sh\n" + body)
    os.chmod(path, os.stat(path).st_mode | stat.S_IXUSR)


class Cli(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.mkdtemp(prefix="hdrac-cli-", dir=os.environ.get("HDRAC_TEST_OUT"))

    def test_view_and_viewlive_import_neither_the_other(self):
        import ast
        pkg = os.path.join(REPO, "tools", "hdrac_tools")

        def imported(name):
            tree = ast.parse(open(os.path.join(pkg, name + ".py")).read())
            out = set()
            for node in ast.walk(tree):
                if isinstance(node, ast.ImportFrom):
                    mod = node.module or ""
                    out.add(mod.split(".")[-1])
                    if not mod:  # from . import a, b
                        out.update(a.name for a in node.names)
                elif isinstance(node, ast.Import):
                    out.update(a.name.split(".")[-1] for a in node.names)
            return out
        self.assertIn("viewpage", imported("view"))
        self.assertIn("viewpage", imported("viewlive"))
        self.assertNotIn("viewlive", imported("view"))
        self.assertNotIn("view", imported("viewlive"))
        self.assertFalse({"view", "viewlive"} & imported("viewpage"))

    def test_usage(self):
        r = run()
        self.assertEqual(r.returncode, 2)
        self.assertIn("usage: hdrac COMMAND", r.stdout)
        r = run("--help")
        self.assertEqual(r.returncode, 0)
        for cmd in ("launch", "target", "metrics", "plot", "spy", "replay", "bench"):
            self.assertIn(f"\n  {cmd} ", r.stdout)
        r = run("frobnicate")
        self.assertEqual(r.returncode, 2)
        self.assertIn("unknown command 'frobnicate'", r.stderr)
        for cmd in ("launch", "target", "metrics", "plot"):
            r = run(cmd, "--help")
            self.assertEqual(r.returncode, 0, cmd)
            self.assertIn(f"usage: hdrac {cmd}", r.stdout)

    def test_launch_refuses_the_memory_transport(self):
        r = run("launch", os.path.join(REPO, "scenarios", "example2.yaml"), "--transport", "memory")
        self.assertEqual(r.returncode, 2, r.stderr)
        self.assertIn("--transport memory joins buses within one process", r.stderr)
        self.assertEqual(len(r.stderr.strip().splitlines()), 1, r.stderr)

    def test_target_refuses_what_the_controller_would_reject(self):
        # (sending a valid one is e2e.target's part, over LCM)
        for args, why in ((["0", "0.2"], "the following arguments are required|expected 3 arguments"),
                          (["0", "nan", "0.8"], "not finite"),
                          (["0", "0.2", "0.8", "--step", "--orientation", "1", "0", "0", "0.1"],
                           "norm 1.00498756.*--normalize"),
                          (["0", "0.2", "0.8", "--step", "--orientation", "0", "0", "0", "0"], "not a quaternion"),
                          (["0", "0.2", "0.8", "--orientation", "1", "0", "0", "0.1"], "norm 1.00498756.*--normalize"),
                          (["0", "0.2", "0.8", "--orientation", "0", "0", "nan", "1"], "not a quaternion"),
                          (["0", "inf", "0.8"], "not finite"),
                          (["0", "0.2", "0.8", "--repeat", "0"], "--repeat must be at least 1")):
            r = run("target", *args)
            self.assertEqual(r.returncode, 2, (args, r.stderr))
            self.assertRegex(r.stderr, why)

    def test_path_sends_the_waypoints_orientations(self):
        # the block of a scenario with oriented waypoints goes out as it is, less what is the controller's
        # (sending it is e2e.path_command's part, over LCM)
        from hdrac_tools import path
        scenario = os.path.join(REPO, "scenarios", "panda-pose-path.yaml")
        block = path.block_of(scenario)
        self.assertEqual([len(p) for p in block["points"]], [7, 7, 7])
        self.assertEqual(block["max_angular_velocity"], 1.0)
        with open(os.path.join(self.dir, "b.yaml"), "w") as f:
            f.write("kind: waypoints\nfrom_orientation: [1, 0, 0, 0]\npoints: [[0.3, 0.1, 0.5, 0, 1, 0, 0]]\n")
        self.assertNotIn("from_orientation", path.block_of(os.path.join(self.dir, "b.yaml")))
        # the start's rates are the controller's too; from_rest is the user's
        with open(os.path.join(self.dir, "c.yaml"), "w") as f:
            f.write("kind: line\nto: [0.3, 0.1, 0.5]\nfrom_velocity: [1, 0, 0, 0, 0, 0]\n"
                    "from_acceleration: [0, 0, 0, 0, 0, 0]\nfrom_rest: true\n")
        block = path.block_of(os.path.join(self.dir, "c.yaml"))
        self.assertEqual(block, {"kind": "line", "to": [0.3, 0.1, 0.5], "from_rest": True})

    def test_target_from_rest(self):
        import json
        from hdrac_tools import target

        class Types:
            class trajectory_t:
                pass
        for argv, want in ((["0.3", "0.1", "0.5"], {"kind": "waypoints", "points": [[0.3, 0.1, 0.5]]}),
                           (["0.3", "0.1", "0.5", "--from-rest"],
                            {"kind": "waypoints", "points": [[0.3, 0.1, 0.5]], "from_rest": True})):
            self.assertEqual(json.loads(target.move(target.parser().parse_args(argv), Types).text), want)

    def test_runs_from_anywhere_through_a_symlink(self):
        link = os.path.join(self.dir, "hdrac")
        os.symlink(HDRAC, link)
        r = subprocess.run([link, "--help"], capture_output=True, text=True, cwd="/")
        self.assertEqual(r.returncode, 0, r.stderr)

    def test_replay_and_bench_pass_arguments_and_exit_code(self):
        build = os.path.join(self.dir, "build")
        script(os.path.join(build, "bin", "hdrac-replay"), 'echo "replay:$*"; exit 5\n')
        script(os.path.join(build, "bin", "hdrac-bench"), 'echo "bench:$*"; exit 0\n')
        r = run("replay", "some log.lcmlog", "--verbose", env={"HDRAC_BUILD_DIR": build})
        self.assertEqual((r.returncode, r.stdout), (5, "replay:some log.lcmlog --verbose\n"))
        r = run("bench", "-o", "out/b.json", env={"HDRAC_BUILD_DIR": build})
        self.assertEqual((r.returncode, r.stdout), (0, "bench:-o out/b.json\n"))

    def test_replay_and_bench_not_built(self):
        empty = os.path.join(self.dir, "empty")
        os.makedirs(empty)
        for cmd, prog in (("replay", "hdrac-replay"), ("bench", "hdrac-bench")):
            r = run(cmd, "x.lcmlog", env={"HDRAC_BUILD_DIR": empty})
            self.assertEqual(r.returncode, 127, cmd)
            self.assertIn(f"{empty}/bin/{prog} is not built", r.stderr)

    def test_bench_refuses_an_experiment_its_transport_makes_empty(self):
        bench = os.path.join(os.environ.get("HDRAC_BUILD_DIR", os.path.join(REPO, "build")), "bin", "hdrac-bench")
        if not os.path.exists(bench):
            self.fail(f"{bench} is not built")
        for args, why in ((["--promote-lcm-threads"], "it needs --transport lcm"),
                          (["--promote-lcm-threads", "--transport", "udpm"], "it needs --transport lcm"),
                          (["--transport", "tcp"], "--transport wants udpm or lcm")):
            r = subprocess.run([bench, *args], capture_output=True, text=True, timeout=30)
            self.assertEqual(r.returncode, 2, args)
            self.assertIn(why, r.stderr)
            self.assertEqual(r.stderr.count("\n"), 1, r.stderr)

    def test_spy_needs_the_jar(self):
        empty = os.path.join(self.dir, "nojar")
        os.makedirs(empty)
        r = run("spy", env={"HDRAC_BUILD_DIR": empty})
        self.assertEqual(r.returncode, 2)
        self.assertIn("hdrac-lcmtypes.jar is not built", r.stderr)

    def test_spy_command_puts_the_jar_first_on_the_classpath(self):
        from hdrac_tools import spy, paths
        os.environ["CLASSPATH"] = "/elsewhere/x.jar"
        argv, env = spy.spy_command(["--lcm-url=udpm://239.255.76.67:7999?ttl=0"])
        self.assertEqual(argv, [os.path.join(paths.lcm_site(), "bin", "lcm-spy"),
                                "--lcm-url=udpm://239.255.76.67:7999?ttl=0"])
        self.assertEqual(env["CLASSPATH"], paths.types_jar() + ":/elsewhere/x.jar")
        self.assertTrue(os.path.isfile(paths.types_jar()))

    def test_missing_types_are_explained(self):
        empty = os.path.join(self.dir, "notypes")
        os.makedirs(empty)
        r = run("metrics", "x.lcmlog", env={"HDRAC_BUILD_DIR": empty})
        self.assertEqual(r.returncode, 2)
        self.assertIn("generated Python types are not in", r.stderr)


if __name__ == "__main__":
    if os.environ.get("HDRAC_TEST_OUT"):  # a fresh output folder per run
        shutil.rmtree(os.environ["HDRAC_TEST_OUT"], ignore_errors=True)
        os.makedirs(os.environ["HDRAC_TEST_OUT"])
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "support"))
    import unittest_main
    unittest_main.main()
