"""tools/hdrac plot: the figures it writes, overlays, the progress bar, and its errors."""
import os
import shutil
import struct
import subprocess
import sys
import tempfile
import unittest
import zlib

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import synthlog  # noqa: E402

HDRAC = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))), "tools", "hdrac")
LOCKSTEP_FIGURES = ["xy_path.png", "position_error.png", "wrist_joints.png", "singularity.png", "torques.png", "limits.png"]


def run(*args, env=None):
    return subprocess.run([HDRAC, *args], capture_output=True, text=True, timeout=300,
                          env=dict(os.environ, **(env or {})))


def png_size(path):
    """(width, height) from the IHDR chunk, after checking the signature and the chunk's CRC."""
    with open(path, "rb") as f:
        head = f.read(33)
    assert head[:8] == b"\x89PNG\r\n\x1a\n", f"{path}: not a PNG"
    length, kind = struct.unpack(">I4s", head[8:16])
    assert kind == b"IHDR" and length == 13, f"{path}: no IHDR"
    assert zlib.crc32(head[12:29]) == struct.unpack(">I", head[29:33])[0], f"{path}: bad IHDR CRC"
    return struct.unpack(">II", head[16:24])


class Plot(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.dir = tempfile.mkdtemp(prefix="hdrac-plot-", dir=os.environ.get("HDRAC_TEST_OUT"))
        cls.darac = synthlog.write(os.path.join(cls.dir, "darac.lcmlog"), scheme="darac")
        cls.hdrac = synthlog.write(os.path.join(cls.dir, "hdrac.lcmlog"), scheme="hdrac", damping="rho3")

    def check_pngs(self, out_dir, stdout, names):
        printed = stdout.split()
        self.assertEqual(printed, [os.path.join(out_dir, n) for n in names])
        self.assertEqual(sorted(os.listdir(out_dir)), sorted(names))
        for p in printed:
            w, h = png_size(p)
            self.assertGreater(w, 400, p)
            self.assertGreater(h, 400, p)
            self.assertGreater(os.path.getsize(p), 10000, p)

    def test_one_log(self):
        out = os.path.join(self.dir, "one")
        r = run("plot", self.darac, "-o", out)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.check_pngs(out, r.stdout, LOCKSTEP_FIGURES)

    def test_default_directory_is_beside_the_log(self):
        r = run("plot", self.hdrac)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.check_pngs(os.path.join(self.dir, "hdrac-plots"), r.stdout, LOCKSTEP_FIGURES)

    def test_overlay_with_a_realtime_log_adds_the_timing_figure(self):
        rt = synthlog.write(os.path.join(self.dir, "rt.lcmlog"), scheme="hdrac", realtime=True)
        out = os.path.join(self.dir, "overlay")
        r = run("plot", self.darac, self.hdrac, rt, "-o", out)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.check_pngs(out, r.stdout, LOCKSTEP_FIGURES + ["timing.png"])

    def test_labels_come_from_the_config(self):
        sys.path.insert(0, os.path.join(os.path.dirname(HDRAC)))
        from hdrac_tools import logread, plots
        logs = [logread.read_log(p) for p in (self.darac, self.hdrac)]
        self.assertEqual(plots.labels(logs), ["darac / rho2", "hdrac / rho3"])
        same = [logread.read_log(self.darac), logread.read_log(self.darac)]
        self.assertEqual(plots.labels(same), ["darac / rho2 (darac.lcmlog)", "darac / rho2 (darac.lcmlog)"])

    def test_progress_bar(self):
        out = os.path.join(self.dir, "progress")
        r = run("plot", self.darac, "-o", out, env={"HDRAC_PROGRESS": "1"})
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("reading darac.lcmlog [", r.stderr)
        self.assertIn("100%", r.stderr)
        r = run("plot", self.darac, "-o", out)
        self.assertNotIn("reading", r.stderr)

    def test_no_hdrac_channels_fails_clearly(self):
        import lcm
        path = os.path.join(self.dir, "foreign.lcmlog")
        log = lcm.EventLog(path, "w", overwrite=True)
        log.write_event(1, "POSE", b"\x00" * 16)
        log.close()
        out = os.path.join(self.dir, "foreign-out")
        r = run("plot", path, "-o", out)
        self.assertEqual(r.returncode, 2)
        self.assertEqual(r.stderr.strip().splitlines(),
                         [f"hdrac plot: {path}: no hdrac channels (HDRAC_STATE, HDRAC_STATUS, ...) in this log "
                          f"(channels: POSE)"])
        self.assertFalse(os.path.exists(out))
        r = run("plot", self.darac, path, "-o", out)
        self.assertEqual(r.returncode, 2)
        self.assertIn("no hdrac channels", r.stderr)
        self.assertFalse(os.path.exists(out))


if __name__ == "__main__":
    if os.environ.get("HDRAC_TEST_OUT"):  # a fresh output folder per run
        shutil.rmtree(os.environ["HDRAC_TEST_OUT"], ignore_errors=True)
        os.makedirs(os.environ["HDRAC_TEST_OUT"])
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "support"))
    import unittest_main
    unittest_main.main()
