"""tools/hdrac plot: the figures it writes, overlays, the progress bar, and its errors."""
import os
import shutil
import struct
import subprocess
import sys
import tempfile
import unittest
import warnings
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


def _tables_equal(test, a, b):
    sys.path.insert(0, os.path.dirname(HDRAC))
    from hdrac_tools import logread, plots
    for t in logread.TABLES.values():
        ta, tb = plots._table(a, t), getattr(b, t)   # with the derived series, which the thinned log holds
        test.assertEqual(sorted(ta), sorted(tb), t)
        for k in ta:
            test.assertEqual((ta[k].dtype, ta[k].shape), (tb[k].dtype, tb[k].shape), f"{t}.{k}")
            if ta[k].dtype == object:
                test.assertEqual(ta[k].tolist(), tb[k].tolist(), f"{t}.{k}")
            else:
                test.assertEqual(ta[k].tobytes(), tb[k].tobytes(), f"{t}.{k}")


class Thinning(unittest.TestCase):
    """plot --max-points: each series thinned to its min/max envelope as the log is read."""

    @classmethod
    def setUpClass(cls):
        import longlog
        cls.dir = tempfile.mkdtemp(prefix="hdrac-thin-", dir=os.environ.get("HDRAC_TEST_OUT"))
        cls.short = synthlog.write(os.path.join(cls.dir, "short.lcmlog"), scheme="hdrac")
        cls.rt = synthlog.write(os.path.join(cls.dir, "rt.lcmlog"), scheme="hdrac", realtime=True)
        # 20 runs back to back: 20 000 states, 40 times the 500 buckets
        cls.long = longlog.write(cls.short, os.path.join(cls.dir, "long.lcmlog"), 20)

    def test_a_log_shorter_than_the_resolution_is_read_and_drawn_unchanged(self):
        sys.path.insert(0, os.path.dirname(HDRAC))
        from hdrac_tools import logread, plots
        for path in (self.short, self.rt):
            full = logread.read_log(path)
            thin = logread.read_log(path, thin=plots.thinning(len(full.state["utime"])))
            self.assertEqual(set(thin.thinned.values()), {1})
            _tables_equal(self, full, thin)
        out_full, out_thin = os.path.join(self.dir, "full"), os.path.join(self.dir, "thin")
        r = run("plot", self.short, self.rt, "-o", out_full)
        self.assertEqual(r.returncode, 0, r.stderr)
        r = run("plot", self.short, self.rt, "-o", out_thin, "--max-points", "5000")
        self.assertEqual(r.returncode, 0, r.stderr)
        names = sorted(os.listdir(out_full))
        self.assertIn("timing.png", names)
        self.assertEqual(sorted(os.listdir(out_thin)), names)
        for n in names:
            with open(os.path.join(out_full, n), "rb") as f, open(os.path.join(out_thin, n), "rb") as g:
                self.assertEqual(f.read(), g.read(), n)

    def test_every_extreme_survives(self):
        sys.path.insert(0, os.path.dirname(HDRAC))
        import numpy as np
        from hdrac_tools import logread, plots
        full = logread.read_log(self.long)
        thin = logread.read_log(self.long, thin=plots.thinning(500))
        self.assertGreater(len(full.state["utime"]), 19000)
        for t in ("state", "command", "status", "timing", "plant_status"):
            ft, tt = plots._table(full, t), getattr(thin, t)
            n, width = len(ft["utime"]), thin.thinned[t]
            self.assertGreater(width, 1, t)
            buckets = -(-n // width)
            self.assertLessEqual(buckets, 1000, t)
            for k, col in ft.items():
                if col.dtype == object:
                    self.assertEqual(tt[k][-1], col[-1], f"{t}.{k}")
                    continue
                if col.dtype.kind != "f" or not np.isnan(col).any():
                    self.assertEqual(tt[k].min(axis=0).tobytes(), col.min(axis=0).tobytes(), f"{t}.{k}")
                    self.assertEqual(tt[k].max(axis=0).tobytes(), col.max(axis=0).tobytes(), f"{t}.{k}")
                if full.undecodable.get(full.prefix + {v: c for c, v in logread.TABLES.items()}[t]):
                    continue  # the buckets count the messages, and some of this channel's did not decode
                self.assertEqual(len(tt["utime"]), 2 * buckets, t)  # every bucket holds several rows
                col = col.astype(float) if col.dtype.kind == "b" else col
                pad = buckets * width - n
                shaped = np.concatenate([col, np.full((pad,) + col.shape[1:], np.nan if col.dtype.kind == "f"
                                                      else col[-1])]).reshape((buckets, width) + col.shape[1:])
                with warnings.catch_warnings():  # a bucket all NaN stays NaN
                    warnings.simplefilter("ignore", RuntimeWarning)
                    lo, hi = np.nanmin(shaped, axis=1), np.nanmax(shaped, axis=1)
                got = tt[k].astype(float) if tt[k].dtype.kind == "b" else tt[k]
                self.assertEqual(got[0::2].tobytes(), lo.astype(got.dtype).tobytes(), f"{t}.{k} minima")
                self.assertEqual(got[1::2].tobytes(), hi.astype(got.dtype).tobytes(), f"{t}.{k} maxima")
            for k, v in thin.first_rows[t].items():
                self.assertEqual(np.asarray(v).tolist(), np.asarray(ft[k][0]).tolist(), f"{t}.{k}")
            for k, v in thin.last_rows[t].items():
                self.assertEqual(np.asarray(v).tolist(), np.asarray(ft[k][-1]).tolist(), f"{t}.{k}")
        self.assertEqual(sorted(thin._targets), plots._status_targets(full))

    def test_max_points_draws_a_long_log(self):
        out = os.path.join(self.dir, "long-plots")
        r = run("plot", self.long, "-o", out, "--max-points", "300")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(sorted(os.listdir(out)), sorted(LOCKSTEP_FIGURES))
        r = run("plot", self.long, "-o", out, "--max-points", "0")
        self.assertEqual(r.returncode, 2)
        self.assertEqual(r.stderr.strip(), "hdrac plot: --max-points must be at least 1")


if __name__ == "__main__":
    if os.environ.get("HDRAC_TEST_OUT"):  # a fresh output folder per run
        shutil.rmtree(os.environ["HDRAC_TEST_OUT"], ignore_errors=True)
        os.makedirs(os.environ["HDRAC_TEST_OUT"])
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "support"))
    import unittest_main
    unittest_main.main()
