"""tools/hdrac view and export on real runs: example 2 with HDRAC and DARAC, launched here in lockstep (real
daemons, real LCM, real logs), opened in headless Chromium (Debian's, SwiftShader WebGL) over the DevTools
protocol; the 7-joint Panda from real runs; and a synthetic log of a 6-joint arm that is not a PUMA. Runs inside tests/netns-run.

Writes <HDRAC_TEST_OUT>/example2.html, the screenshots (example2-end.png is the one in docs/) and
view-figures.json (page size, load time, readback error).
"""
import json
import math
import os
import subprocess
import sys
import tempfile
import time
import unittest

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
HDRAC = os.path.join(REPO, "tools", "hdrac")
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(os.environ["HDRAC_BUILD_DIR"], "lcmtypes"))
sys.path.insert(0, os.path.join(REPO, "tools"))

import chromium  # noqa: E402
import lcm  # noqa: E402
import hdrac as hdrac_types  # noqa: E402
from hdrac_tools import channels as CH  # noqa: E402

OUT = os.environ.get("HDRAC_TEST_OUT") or tempfile.mkdtemp(prefix="hdrac-view-")
PORT = int(os.environ.get("HDRAC_TEST_PORT", "7700"))
URL = f"udpm://239.255.76.67:{PORT}?ttl=0"
READBACK_TOL = 1e-9
FIGURES = {}

CHANNEL_TYPES = CH.TYPES

# A UR5-like arm (standard DH d1 0.089159, a2 -0.425, a3 -0.39225, d4 0.10915, d5 0.09465, d6 0.0823)
# written as the model library reads a chain: joint i's origin Tx(a) Rx(alpha) Tz(d) from frame i-1, axis z.
UR5_ORIGINS = [(0, 0, 0.089159, 0), (0, 0, 0, math.pi / 2), (-0.425, 0, 0, 0), (-0.39225, 0, 0.10915, 0),
               (0, 0, 0.09465, math.pi / 2), (0, 0, 0.0823, -math.pi / 2)]
UR5_EFFORT = [150.0, 150.0, 150.0, 28.0, 28.0, 28.0]


def ur5_urdf(path):
    parts = ['<?xml version="1.0"?>', '<robot name="ur5like">', '<link name="base"/>']
    parent = "base"
    for i, (a, y, d, alpha) in enumerate(UR5_ORIGINS, start=1):
        xyz = (a, -math.sin(alpha) * d, math.cos(alpha) * d)
        parts += [f'<joint name="j{i}" type="revolute"><parent link="{parent}"/><child link="l{i}"/>'
                  f'<origin xyz="{xyz[0]!r} {xyz[1]!r} {xyz[2]!r}" rpy="{alpha!r} 0 0"/><axis xyz="0 0 1"/>'
                  f'<limit lower="-6.28" upper="6.28" effort="{UR5_EFFORT[i - 1]}" velocity="3.14"/></joint>',
                  f'<link name="l{i}"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="2"/>'
                  f'<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>']
        parent = f"l{i}"
    parts += ['<joint name="tool_joint" type="fixed"><parent link="l6"/><child link="tool"/>'
              '<origin xyz="0 0 0.05" rpy="0 0 0"/></joint>', '<link name="tool"/>', '</robot>']
    with open(path, "w") as f:
        f.write("\n".join(parts))
    return path


def ur5_log(path, urdf, steps=400, period_us=5000):
    """A synthetic run of that arm: q_j(t) = 0.3 j + 0.8 sin(2 pi 0.5 t + j); a status per state."""
    log = lcm.EventLog(path, "w", overwrite=True)
    c = hdrac_types.config_t()
    c.utime, c.source = 0, "controller"
    c.text = json.dumps({"name": "ur5-synthetic", "robot": urdf, "controller": {"scheme": "hdrac", "task": "pose",
                                                                                "damping": "rho2"}})
    log.write_event(1, CH.CONFIG, c.encode())
    for k in range(steps):
        t = k * period_us / 1e6
        s = hdrac_types.joint_state_t()
        s.utime, s.seq, s.num_joints, s.flags = k * period_us, k, 6, 0
        s.position = [0.3 * j + 0.8 * math.sin(math.pi * t + j) for j in range(6)]
        s.velocity = [0.8 * math.pi * math.cos(math.pi * t + j) for j in range(6)]
        s.torque_applied = [0.0] * 6
        log.write_event(10 + k * period_us, CH.STATE, s.encode())
        st = hdrac_types.controller_status_t()
        st.utime, st.state_seq = s.utime, s.seq
        st.scheme, st.variant, st.damping, st.task = "hdrac", "svd", "rho2", "pose"
        st.target_position, st.target_orientation = [0.3, 0.2, 0.4], [1.0, 0.0, 0.0, 0.0]
        st.position_error = 0.1 * math.exp(-t)
        st.sigma_min, st.rho, st.rho_r = 0.05, 0.01, 0.0
        st.torque_command = [10.0 * math.sin(t + j) for j in range(6)]
        log.write_event(20 + k * period_us, CH.STATUS, st.encode())
    log.close()
    return path


def run(*args, timeout=120):
    return subprocess.run([HDRAC, *args], capture_output=True, text=True, timeout=timeout)


def logged(path, channel=CH.STATE):
    """The decoded messages of one channel, read here with LCM's own EventLog (not the tools' reader)."""
    cls = getattr(hdrac_types, CHANNEL_TYPES[channel])
    out = []
    for ev in lcm.EventLog(path, "r"):
        if ev.channel == channel:
            out.append(cls.decode(ev.data))
    return out


def as_json(v):
    """A decoded LCM value as the export writes it: lists for arrays, null for a non-finite float."""
    if isinstance(v, (list, tuple)):
        return [as_json(x) for x in v]
    return None if isinstance(v, float) and not math.isfinite(v) else v


def wrap(a):
    return (np.asarray(a) + math.pi) % (2 * math.pi) - math.pi


def png_pixels(path):
    from PIL import Image
    return np.asarray(Image.open(path).convert("RGB")).astype(int)


def arm_pixels(img, points, margin=40):
    """Pixels of the arm's joint colour (saturated blue) in the box around its projected frames."""
    pts = np.asarray(points)
    x0, y0 = np.maximum(pts.min(axis=0) - margin, 0).astype(int)
    x1, y1 = (pts.max(axis=0) + margin).astype(int)
    box = img[y0:y1, x0:x1]
    blue = (box[..., 2] - box[..., 0] > 60) & (box[..., 2] > 120)
    return int(blue.sum()), box.shape[0] * box.shape[1]


class View(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.logs = {}
        for scheme in ("hdrac", "darac"):
            path = os.path.join(OUT, f"example2-{scheme}.lcmlog")
            # paced at half the launcher's default rate: half the messages a second for lcm-logger to keep up with
            r = run("launch", os.path.join(REPO, "scenarios", "example2.yaml"), "--scheme", scheme, "--lockstep",
                    "--lockstep-rate", "300", "--log", path, "--lcm-url", URL, "-q")
            assert r.returncode == 0, r.stderr
            cls.logs[scheme] = path
        # a trajectory: the circle beyond reach, its first 1.5 s
        cls.circle = os.path.join(OUT, "circle.lcmlog")
        r = run("launch", os.path.join(REPO, "scenarios", "circle-beyond-reach.yaml"), "--duration", "1.5",
                "--lockstep", "--lockstep-rate", "300", "--log", cls.circle, "--lcm-url", URL, "-q")
        assert r.returncode == 0, r.stderr
        cls.page = os.path.join(OUT, "example2.html")
        t0 = time.monotonic()
        r = run("view", cls.logs["hdrac"], cls.logs["darac"], "-o", cls.page)
        assert r.returncode == 0, r.stderr
        FIGURES["page_write_s"] = round(time.monotonic() - t0, 3)
        FIGURES["page_bytes"] = os.path.getsize(cls.page)
        cls.browser = chromium.Chromium(1280, 800).__enter__()

    @classmethod
    def tearDownClass(cls):
        if getattr(cls, "browser", None):
            cls.browser.__exit__(None, None, None)
        with open(os.path.join(OUT, "view-figures.json"), "w") as f:
            json.dump(FIGURES, f, indent=2)
        print("figures:", json.dumps(FIGURES), file=sys.stderr)

    def open(self, url):
        t0 = time.monotonic()
        page = self.browser.open(url)
        page.wait_for("window.hdracView && hdracView.ready")
        return page, time.monotonic() - t0

    def test_page_loads_offline_plays_from_zero(self):
        url = "file://" + self.page
        page, wall = self.open(url)
        # All in the page's own clock: on a loaded machine the test may see the page seconds after it began
        # to play, or after the end of the 4 s run (then it has stopped at the end, having played it all).
        first = page.eval("[hdracView.time(), hdracView.playing(), hdracView.sincePlayOrigin(), hdracView.duration()]")
        page.pump(1.0)
        later = page.eval("[hdracView.time(), hdracView.playing(), hdracView.sincePlayOrigin()]")
        FIGURES["page_load_ms"] = round(page.eval("hdracView.loadMs"), 1)
        FIGURES["open_to_ready_s"] = round(wall, 3)
        self.assertEqual(page.console_errors, [])
        self.assertEqual({u.split("#")[0] for u in page.requests}, {url}, page.requests)
        t, playing, since, end = first
        self.assertIsNotNone(since, "it never played by itself")
        # t = 0 was `since` ms ago: the time shown is what has been played since, to a drawing interval
        self.assertLessEqual(t, min(end, since / 1000 + 1e-3), "did not start from t = 0")
        self.assertGreater(t, min(end, since / 1000) - 1.0, "time does not advance at speed 1 while playing")
        if playing:
            self.assertGreater(later[0], t + 0.5 * min(1.0, end - t), "time does not advance while playing")
        else:
            self.assertEqual(t, end, "stopped before the end of the run")
        logs = page.eval("hdracView.logs()")
        self.assertEqual([(d["num_joints"], d["boundary"], d["robot"]) for d in logs],
                         [(6, True, "puma560")] * 2)
        page.close()

    def test_hash_opens_paused_at_time(self):
        states = logged(self.logs["hdrac"])
        t = np.array([s.utime for s in states]) / 1e6
        page, _ = self.open("file://" + self.page + "#t=2.5")
        page.pump(0.5)
        now, playing, k = page.eval("[hdracView.time(), hdracView.playing(), hdracView.frame(0)]")
        self.assertFalse(playing)
        self.assertEqual(now, 2.5)
        self.assertEqual(k, int(np.searchsorted(t - t[0], 2.5, side="right") - 1))
        self.assertEqual(page.console_errors, [])
        page.close()

    def test_seek_puts_every_joint_at_the_logged_q(self):
        page, _ = self.open("file://" + self.page + "#t=0")
        q = {s: np.array([m.position for m in logged(p)]) for s, p in self.logs.items()}
        n = len(q["hdrac"])
        got = page.eval(f"""(() => {{
            const out = [];
            for (let k = 0; k < {n}; ++k) {{
              const f = hdracView.seek(k);
              out.push([f, hdracView.jointAngles(0), hdracView.jointAngles(1)]);
            }}
            return out; }})()""", timeout=120)
        self.assertEqual(len(got), n)
        worst = 0.0
        for k, (frames, a0, a1) in enumerate(got):
            self.assertEqual(frames[0], k)
            worst = max(worst, np.abs(wrap(np.array(a0) - q["hdrac"][k])).max(),
                        np.abs(wrap(np.array(a1) - q["darac"][frames[1]])).max())
        FIGURES["readback_max_abs_error_rad"] = worst
        FIGURES["readback_frames"] = n
        self.assertLess(worst, READBACK_TOL)
        self.assertEqual(page.console_errors, [])
        page.close()

    def test_screenshots_differ_and_show_the_arm(self):
        page, _ = self.open("file://" + self.page + "#t=0")
        page.eval("hdracView.seekTime(0.3)")
        page.pump(0.3)
        early = page.screenshot(os.path.join(OUT, "example2-0.3s.png"))
        page.eval("hdracView.seek(hdracView.logs()[0].frames - 1)")
        page.pump(0.3)
        end = page.screenshot(os.path.join(OUT, "example2-end.png"))
        a, b = png_pixels(early), png_pixels(end)
        changed = int((np.abs(a - b).sum(axis=2) > 30).sum())
        FIGURES["screenshot_pixels_changed"] = changed
        self.assertGreater(changed, 500, "the two moments look the same")
        blue, area = arm_pixels(b, page.eval("hdracView.screenPoints(0)"))
        FIGURES["final_frame_arm_pixels"] = [blue, area]
        self.assertGreater(blue, 0.02 * area, "no arm where the arm's frames project")
        # and the same box in a blank canvas would have none: the check can fail
        blank = np.full_like(b, [238, 240, 243])
        self.assertEqual(arm_pixels(blank, page.eval("hdracView.screenPoints(0)"))[0], 0)
        page.close()

    def check_desired(self, page_path, log_path, max_frames=None):
        """The page's desired path and set-point are the log's x_d at each frame (the last status at or
        before the frame's state), read back through the hook."""
        states = logged(log_path)
        status = logged(log_path, CH.STATUS)
        st_ut = np.array([m.utime for m in status])
        xd = np.array([m.desired_position for m in status])
        t0 = min(states[0].utime, status[0].utime)
        page, _ = self.open("file://" + page_path + "#t=0")
        frames = page.eval("hdracView.logs()[0].frames")
        if max_frames:
            self.assertLessEqual(frames, max_frames)
            self.assertGreater(frames, max_frames // 4)
        else:
            self.assertEqual(frames, len(states))
        self.assertEqual(page.eval("hdracView.desired(0).points"), frames)
        got = page.eval(f"""(() => {{
            const out = [];
            for (let k = 0; k < {frames}; ++k) {{ hdracView.seek(k); out.push([hdracView.time(), hdracView.desired(0).setpoint]); }}
            return out; }})()""", timeout=120)
        moved = 0
        for k, (t, sp) in enumerate(got):
            i = int(np.searchsorted(st_ut, round(t * 1e6) + t0, side="right")) - 1
            self.assertGreaterEqual(i, 0)
            self.assertIsNotNone(sp, f"no set-point at frame {k}")
            self.assertLess(np.abs(np.array(sp) - xd[i]).max(), 1e-12, f"frame {k}")
            moved = max(moved, float(np.linalg.norm(np.array(sp) - np.array(got[0][1]))))
        self.assertGreater(moved, 0.01, "the set-point does not move")
        self.assertEqual(page.console_errors, [])
        page.close()

    def test_desired_path_and_moving_setpoint(self):
        out = os.path.join(OUT, "circle.html")
        r = run("view", self.circle, "-o", out)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.check_desired(out, self.circle)
        # a step target: no path, no set-point
        page, _ = self.open("file://" + self.page + "#t=0")
        self.assertEqual(page.eval("hdracView.desired(0)")["points"], 0)
        self.assertIsNone(page.eval("hdracView.desired(0)")["setpoint"])
        page.close()

    def test_stream_keeps_the_last_state_of_each_span(self):
        out = os.path.join(OUT, "circle-stream.html")
        r = run("view", self.circle, "-o", out, "--stream", "--max-frames", "100")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.check_desired(out, self.circle, max_frames=100)

    def test_the_page_reads_only_its_columns(self):
        """view reads a log whole but only view.COLUMNS: every scene the same, to the bit, as from every column."""
        from hdrac_tools import logread, view
        urdf = ur5_urdf(os.path.join(OUT, "ur5like-columns.urdf"))
        for path in (self.logs["hdrac"], self.circle, ur5_log(os.path.join(OUT, "ur5like-columns.lcmlog"), urdf)):
            for frames in (view.MAX_FRAMES, 50):
                whole = view.log_scene(logread.read_log(path), "x", frames)
                some = view.log_scene(logread.read_log(path, columns=view.COLUMNS, window=logread.Window(None)),
                                      "x", frames)
                self.assertEqual(json.dumps(some, sort_keys=True), json.dumps(whole, sort_keys=True), (path, frames))

    def test_the_page_keeps_only_the_rows_of_its_frames(self):
        """Without --stream view reads a log twice and keeps only the rows its frames use (view.read_scene_log):
        every scene the same, to the bit, as from the whole log, at frame counts that keep every state, a few
        of them, or one; and it keeps at most about two rows per frame of each table."""
        from hdrac_tools import logread, view
        urdf = ur5_urdf(os.path.join(OUT, "ur5like-rows.urdf"))
        for path in (self.logs["hdrac"], self.circle, ur5_log(os.path.join(OUT, "ur5like-rows.lcmlog"), urdf)):
            full = logread.read_log(path)
            for frames in (view.MAX_FRAMES, 50, 7, 1):
                whole = view.log_scene(full, "x", frames)
                log, states = view.read_scene_log(path, max_frames=frames)
                self.assertEqual(states, len(full.state["utime"]))
                some = view.log_scene(log, "x", frames, states)
                self.assertEqual(json.dumps(some, sort_keys=True), json.dumps(whole, sort_keys=True), (path, frames))
                shown = min(states, frames)
                self.assertEqual(len(log.state["utime"]), shown)
                for table in ("status", "command", "target"):
                    self.assertLessEqual(len(getattr(log, table).get("utime", ())), shown + 2, (path, frames, table))
                if frames < states:
                    self.assertLess(len(log.status["utime"]), len(full.status["utime"]))

    def test_any_arm_from_its_urdf(self):
        urdf = ur5_urdf(os.path.join(OUT, "ur5like.urdf"))
        log = ur5_log(os.path.join(OUT, "ur5like.lcmlog"), urdf)
        html = os.path.join(OUT, "ur5like.html")
        r = run("view", log, "-o", html)
        self.assertEqual(r.returncode, 0, r.stderr)
        page, _ = self.open("file://" + html + "#t=0")
        info = page.eval("hdracView.logs()")
        self.assertEqual([(d["num_joints"], d["boundary"], d["robot"]) for d in info], [(6, False, "ur5like")])
        q = np.array([m.position for m in logged(log)])
        got = page.eval(f"Array.from({{length: {len(q)}}}, (_, k) => (hdracView.seek(k), hdracView.jointAngles(0)))")
        self.assertLess(np.abs(wrap(np.array(got) - q)).max(), READBACK_TOL)
        page.eval("hdracView.seekTime(1.0)")
        page.pump(0.3)
        shot = png_pixels(page.screenshot(os.path.join(OUT, "ur5like.png")))
        blue, area = arm_pixels(shot, page.eval("hdracView.screenPoints(0)"))
        self.assertGreater(blue, 0.02 * area)
        self.assertEqual(page.console_errors, [])
        page.close()
        # a long log is thinned to --max-frames states, first and last kept, each still at its logged q
        r = run("view", log, "--max-frames", "50", "-o", html)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("400 states, 50 of them shown", r.stderr)
        page, _ = self.open("file://" + html + "#t=0")
        kept = np.unique(np.linspace(0, len(q) - 1, 50).round().astype(int))
        self.assertEqual(page.eval("hdracView.logs()")[0]["frames"], 50)
        got = page.eval("Array.from({length: 50}, (_, k) => (hdracView.seek(k), hdracView.jointAngles(0)))")
        self.assertLess(np.abs(wrap(np.array(got) - q[kept])).max(), READBACK_TOL)
        self.assertAlmostEqual(page.eval("hdracView.duration()"), (len(q) - 1) * 0.005, places=12)
        page.close()

    def test_panda_from_a_real_run(self):
        """The 7-joint Panda, launched here (real daemons, lockstep), HDRAC beside DARAC."""
        logs = []
        for scheme in ("hdrac", "darac"):
            path = os.path.join(OUT, f"panda-selfmotion-{scheme}.lcmlog")
            r = run("launch", os.path.join(REPO, "scenarios", "panda-selfmotion.yaml"), "--scheme", scheme,
                    "--lockstep", "--duration", "0.6", "--log", path, "--lcm-url", URL, "-q")
            self.assertEqual(r.returncode, 0, r.stderr)
            logs.append(path)
        html = os.path.join(OUT, "panda-selfmotion.html")
        r = run("view", *logs, "-o", html)
        self.assertEqual(r.returncode, 0, r.stderr)
        page, _ = self.open("file://" + html + "#t=0")
        info = page.eval("hdracView.logs()")
        self.assertEqual([(d["num_joints"], d["boundary"], d["robot"]) for d in info], [(7, False, "panda")] * 2)
        q = [np.array([m.position for m in logged(p)]) for p in logs]
        self.assertEqual({a.shape[1] for a in q}, {7})
        got = page.eval(f"""Array.from({{length: {len(q[0])}}}, (_, k) => {{
            const f = hdracView.seek(k); return [f, hdracView.jointAngles(0), hdracView.jointAngles(1)]; }})""",
                        timeout=120)
        worst = max(max(np.abs(wrap(np.array(a0) - q[0][k])).max(), np.abs(wrap(np.array(a1) - q[1][f[1]])).max())
                    for k, (f, a0, a1) in enumerate(got))
        FIGURES["panda_readback_max_abs_error_rad"] = worst
        self.assertLess(worst, READBACK_TOL)
        page.eval("hdracView.seek(hdracView.logs()[0].frames - 1)")
        page.pump(0.3)
        shot = png_pixels(page.screenshot(os.path.join(OUT, "panda-selfmotion-end.png")))
        blue, area = arm_pixels(shot, page.eval("hdracView.screenPoints(0)"))
        self.assertGreater(blue, 0.02 * area, "no arm where the Panda's frames project")
        self.assertEqual(page.console_errors, [])
        page.close()

    def test_setpoint_frame_beside_the_tool_frame(self):
        """A pose-task trajectory that turns the tool (panda-pose-path, its first 3 s: the 60 degree turn):
        the set-point's frame is HDRAC_STATUS.desired_orientation at every frame, drawn beside the tool
        frame, which is the model's tool orientation of the frame's q; the checkbox hides it."""
        log = os.path.join(OUT, "panda-pose-path.lcmlog")
        r = run("launch", os.path.join(REPO, "scenarios", "panda-pose-path.yaml"), "--duration", "3",
                "--lockstep", "--lockstep-rate", "300", "--log", log, "--lcm-url", URL, "-q")
        self.assertEqual(r.returncode, 0, r.stderr)
        html = os.path.join(OUT, "panda-pose-path.html")
        r = run("view", log, "-o", html)
        self.assertEqual(r.returncode, 0, r.stderr)
        states, status = logged(log), logged(log, CH.STATUS)
        st_ut = np.array([m.utime for m in status])
        qd = np.array([m.desired_orientation for m in status])
        ee = np.array([m.ee_orientation for m in status])
        t0 = min(states[0].utime, status[0].utime)
        page, _ = self.open("file://" + html + "#t=0")
        frames = page.eval("hdracView.logs()[0].frames")
        self.assertEqual(frames, len(states))
        got = page.eval(f"""Array.from({{length: {frames}}}, (_, k) => {{
            hdracView.seek(k); const d = hdracView.desired(0); return [hdracView.time(), d.orientation, d.tool]; }})""",
                        timeout=120)
        worst_qd = worst_tool = turned = 0.0
        for k, (t, q, tool) in enumerate(got):
            i = int(np.searchsorted(st_ut, round(t * 1e6) + t0, side="right")) - 1
            self.assertIsNotNone(q, f"no set-point frame at frame {k}")
            worst_qd = max(worst_qd, float(np.abs(np.array(q) - qd[i]).max()))
            # the tool frame of the state, the status's tool pose of the same state (up to the sign)
            if status[i].state_seq == states[k].seq:
                worst_tool = max(worst_tool, min(np.abs(np.array(tool) - ee[i]).max(), np.abs(np.array(tool) + ee[i]).max()))
            turned = max(turned, 2 * math.acos(min(1.0, abs(float(np.dot(q, got[0][1]))))))
        FIGURES["setpoint_frame"] = {"frames": frames, "max_abs_error": worst_qd, "tool_frame_max_abs_error": worst_tool,
                                     "turn_rad": turned}
        self.assertLess(worst_qd, 1e-12)
        self.assertLess(worst_tool, 1e-9)
        self.assertGreater(turned, 0.5, "the set-point's frame does not turn")
        # drawn: hiding it changes the pixels about the tool
        page.eval(f"hdracView.seek({frames // 2})")
        page.pump(0.3)
        shown = png_pixels(page.screenshot(os.path.join(OUT, "panda-pose-path-setpoint-frame.png")))
        page.eval("document.getElementById('setframe').click()")
        page.pump(0.3)
        self.assertIsNone(page.eval("hdracView.desired(0).orientation"))
        hidden = png_pixels(page.screenshot(os.path.join(OUT, "panda-pose-path-no-setpoint-frame.png")))
        x, y = np.asarray(page.eval("hdracView.screenPoints(0)"))[-1].astype(int)
        box = (slice(max(y - 120, 0), y + 120), slice(max(x - 120, 0), x + 120))
        diff = np.abs(shown - hidden).sum(axis=2) > 30
        r = page.eval("(() => { const b = document.getElementById('setframe').getBoundingClientRect(); "
                      "return [b.left, b.top, b.right, b.bottom]; })()")
        diff[max(int(r[1]) - 4, 0):int(r[3]) + 5, max(int(r[0]) - 4, 0):int(r[2]) + 5] = False   # the checkbox
        changed = int(diff[box].sum())
        elsewhere = int(diff.sum()) - changed
        FIGURES["setpoint_frame"].update({"pixels_changed_about_the_tool": changed, "pixels_changed_elsewhere": elsewhere})
        self.assertGreater(changed, 50, "hiding the set-point's frame changes nothing about the tool")
        self.assertEqual(elsewhere, 0)
        self.assertEqual(page.console_errors, [])
        page.close()
        # a step target, a position-task path: no set-point frame
        circle = os.path.join(OUT, "circle-frame.html")
        self.assertEqual(run("view", self.circle, "-o", circle).returncode, 0)
        for url in (self.page, circle):
            page, _ = self.open("file://" + url + "#t=0")
            self.assertIsNone(page.eval("hdracView.desired(0).orientation"), url)
            page.close()

    def test_export_round_trip(self):
        from mcap.reader import make_reader
        for scheme, path in self.logs.items():
            out = os.path.join(OUT, f"example2-{scheme}.mcap")
            r = run("export", path, "-o", out)
            self.assertEqual(r.returncode, 0, r.stderr)
            events = list(lcm.EventLog(path, "r"))
            with open(out, "rb") as f:
                reader = make_reader(f)
                got = list(reader.iter_messages(log_time_order=False))
                schemas = {s.name: json.loads(s.data) for s in reader.get_summary().schemas.values()}
            self.assertEqual(len(got), len(events))
            per_channel = {}
            for ev in events:
                per_channel.setdefault(ev.channel, []).append(ev)
            exported = {}
            for schema, channel, message in got:
                exported.setdefault(channel.topic, []).append((schema, channel, message))
            self.assertEqual({k: len(v) for k, v in exported.items()}, {k: len(v) for k, v in per_channel.items()})
            for topic, evs in per_channel.items():
                cls = getattr(hdrac_types, CHANNEL_TYPES[topic])
                for ev, (schema, channel, message) in zip(evs, exported[topic]):
                    self.assertEqual(message.log_time, ev.timestamp * 1000)
                    self.assertEqual(schema.name, "hdrac." + CHANNEL_TYPES[topic])
                    self.assertEqual(channel.message_encoding, "json")
                    decoded = cls.decode(ev.data)
                    body = json.loads(message.data)
                    self.assertEqual(list(body), list(cls.__slots__))
                    for field in cls.__slots__:
                        self.assertEqual(body[field], as_json(getattr(decoded, field)),
                                         f"{topic} {field} at {ev.timestamp}")
                self.assertEqual(set(schemas["hdrac." + CHANNEL_TYPES[topic]]["properties"]),
                                 set(cls.__slots__))

    def test_errors_are_one_line(self):
        garbage = os.path.join(OUT, "garbage.lcmlog")
        with open(garbage, "wb") as f:
            f.write(os.urandom(4096))
        missing_robot = os.path.join(OUT, "missing-robot.lcmlog")
        ur5_log(missing_robot, os.path.join(OUT, "no-such.urdf"), steps=3)
        cases = [(["view", "/nonexistent/run.lcmlog", "-o", os.path.join(OUT, "x.html")], "no such log file"),
                 (["view", garbage, "-o", os.path.join(OUT, "x.html")], "no hdrac channels"),
                 (["view", missing_robot, "-o", os.path.join(OUT, "x.html")], "is not on this machine"),
                 (["export", "/nonexistent/run.lcmlog", "-o", os.path.join(OUT, "x.mcap")], "no such log file"),
                 (["export", garbage, "-o", os.path.join(OUT, "x.mcap")], "holds no events"),
                 (["view"], "give a LOG")]
        for args, why in cases:
            r = run(*args)
            self.assertEqual(r.returncode, 2, (args, r.stderr))
            self.assertEqual(len(r.stderr.strip().splitlines()), 1, r.stderr)
            self.assertIn(why, r.stderr)
        self.assertFalse(os.path.exists(os.path.join(OUT, "x.html")) or os.path.exists(os.path.join(OUT, "x.mcap")))
        for cmd in ("view", "export"):
            r = run(cmd, "--help")
            self.assertEqual(r.returncode, 0)
            self.assertIn(f"usage: hdrac {cmd}", r.stdout)


if __name__ == "__main__":
    if not chromium.available():
        print(f"FAIL {chromium.CHROMIUM} is not installed (Debian package chromium; scripts/bootstrap.sh installs it)")
        sys.exit(1)
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "support"))
    import unittest_main
    unittest_main.main()
