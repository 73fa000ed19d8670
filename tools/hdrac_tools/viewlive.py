"""tools/hdrac view --live: the 3D page on http://127.0.0.1:PORT/, fed by a running launch over LCM.

Three threads and the HTTP server's, none of which can hold up another's input:
- the LCM thread only copies each message into a latest-wins slot per channel (no decoding, no queue);
- the composer wakes for a new state at most max_rate times a second, decodes the newest state, status,
  target and configuration, runs the robot model and leaves one frame in a latest-wins outbox;
- each page's Server-Sent Events thread sends the newest frame when it is ready for one.
A state that arrives before the composer took the previous one replaces it (counted as skipped). It only
subscribes: it never publishes on LCM.
"""
import json
import math
import signal
import sys
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

from .paths import ToolError, import_types
from .robotmodel import RobotModel, quaternions, urdf_of_config
from .view import render_page, robot_description

CHANNELS = ("HDRAC_STATE", "HDRAC_STATUS", "HDRAC_TARGET", "HDRAC_CONFIG")
KEEPALIVE_S = 10.0
REALTIME_UTIME_FLOOR = 10**12   # µs; below: lockstep simulation time


def _finite(v):
    return v if isinstance(v, (int, float)) and math.isfinite(v) else None


def _finite_list(vs):
    return [_finite(float(v)) for v in vs]


class Slots:
    """Latest-wins slots, one per channel, and a version count of states."""

    def __init__(self):
        self.cond = threading.Condition()
        self.raw = {}
        self.state_version = 0
        self.received = dict.fromkeys(CHANNELS, 0)

    def put(self, name, data):
        with self.cond:
            self.raw[name] = data
            self.received[name] += 1
            if name == "HDRAC_STATE":
                self.state_version += 1
                self.cond.notify_all()

    def take(self, after_version, timeout):
        """Waits for a state newer than after_version; returns (version, copy of the slots)."""
        with self.cond:
            self.cond.wait_for(lambda: self.state_version > after_version, timeout)
            return self.state_version, dict(self.raw)


class Outbox:
    """The newest robot description and frame for the pages (latest wins)."""

    def __init__(self):
        self.cond = threading.Condition()
        self.robot = None        # (version, json text)
        self.frame = None        # (version, json text)
        self.problem = None      # (version, json text): why no frame can be made
        self.version = 0
        self.closed = False

    def publish(self, kind, text):
        with self.cond:
            self.version += 1
            if kind == "robot":
                self.robot = (self.version, text)
                self.frame = None
            elif kind == "problem":
                self.problem = (self.version, text)
            else:
                self.frame = (self.version, text)
            self.cond.notify_all()

    def wait(self, seen, timeout):
        with self.cond:
            self.cond.wait_for(lambda: self.version > seen or self.closed, timeout)
            return self.version, self.robot, self.frame, self.problem, self.closed

    def close(self):
        with self.cond:
            self.closed = True
            self.cond.notify_all()


class Composer(threading.Thread):
    def __init__(self, slots, outbox, types, robot_path, max_rate):
        super().__init__(name="composer", daemon=True)
        self.slots, self.outbox, self.types = slots, outbox, types
        self.fixed_robot = robot_path
        self.min_interval = 1.0 / max_rate
        self.stop = threading.Event()
        self.model = None
        self.robot_key = None
        self.first_utime = None
        self.last = None          # (utime, seq) of the last state composed
        self.composed = 0
        self.skipped = 0
        self.error = None
        self._config = (None, {})  # (raw bytes, parsed) of the last HDRAC_CONFIG

    def run(self):
        seen = 0
        next_at = 0.0
        while not self.stop.is_set():
            version, raw = self.slots.take(seen, timeout=0.5)
            if version == seen:
                continue
            self.skipped += max(0, version - seen - 1)
            seen = version
            try:
                self.compose(raw)
            except ToolError as e:
                if str(e) != self.error:
                    self.error = str(e)
                    print(f"hdrac view: {e}", file=sys.stderr, flush=True)
                    self.outbox.publish("problem", json.dumps({"error": str(e)}))
            next_at = max(next_at + self.min_interval, time.monotonic())
            delay = next_at - time.monotonic()
            if delay > 0:
                self.stop.wait(delay)

    def _decode(self, raw, name, type_name):
        data = raw.get(name)
        if data is None:
            return None
        try:
            return getattr(self.types, type_name).decode(data)
        except ValueError:
            return None

    def _ensure_robot(self, raw, state):
        if raw.get("HDRAC_CONFIG") is not self._config[0]:
            config = self._decode(raw, "HDRAC_CONFIG", "config_t")
            try:
                desc = json.loads(config.text) if config is not None else {}
            except ValueError:
                desc = {}
            self._config = (raw.get("HDRAC_CONFIG"), desc if isinstance(desc, dict) else {})
        have_config, desc = self._config[0] is not None, self._config[1]
        if self.fixed_robot:
            path = self.fixed_robot
        elif not have_config:
            return False            # the daemons publish their configuration within a second
        else:
            path = urdf_of_config(desc)
        ctl = desc.get("controller", {}) if isinstance(desc.get("controller"), dict) else {}
        label = " / ".join(str(ctl[k]) for k in ("scheme", "damping") if ctl.get(k)) or "live"
        if desc.get("name"):
            label = f"{desc['name']}: {label}"
        key = (path, label)
        new_run = self.last is not None and (state.utime < self.last[0] or state.seq < self.last[1])
        if key == self.robot_key and not new_run:
            return True
        if self.model is None or self.model.path != path:
            self.model = RobotModel.load(path)
        if state.num_joints != self.model.num_joints:
            raise ToolError(f"the states have {state.num_joints} joints, the robot model {path} has "
                            f"{self.model.num_joints}")
        self.robot_key = key
        self.first_utime = None
        robot = robot_description(self.model)
        robot["task"] = ctl.get("task", "position")
        self.outbox.publish("robot", json.dumps({"label": label, "robot": robot}, allow_nan=False))
        return True

    def compose(self, raw):
        state = self._decode(raw, "HDRAC_STATE", "joint_state_t")
        if state is None or not self._ensure_robot(raw, state):
            return
        self.last = (state.utime, state.seq)
        if self.first_utime is None:
            self.first_utime = state.utime if state.utime >= REALTIME_UTIME_FLOOR else 0
        pos, rot, wrist = self.model.matrices(list(state.position))
        poses = [c for p, q in zip(pos.tolist(), quaternions(rot).tolist()) for c in p + q]
        status = self._decode(raw, "HDRAC_STATUS", "controller_status_t")
        target = self._decode(raw, "HDRAC_TARGET", "cartesian_target_t")
        pose_task = status is not None and getattr(status, "task", "") == "pose"
        point = pos[-1] if pose_task else wrist
        readout = {}
        tgt = tgt_q = None
        if status is not None:
            g = lambda name: _finite(getattr(status, name, None))  # noqa: E731
            readout = {"err": g("position_error"), "oerr": g("orientation_error"), "sigma": g("sigma_min"),
                       "rho": g("rho"), "rho_r": g("rho_r"), "N": g("sing_N"),
                       "faults": int(getattr(status, "faults", 0) or 0),
                       "tau": _finite_list(getattr(status, "torque_command", []))}
            tgt = _finite_list(getattr(status, "target_position", []))
            if pose_task:
                tgt_q = _finite_list(getattr(status, "target_orientation", []))
        elif target is not None:
            tgt = _finite_list(target.position)
        frame = {"seq": state.seq, "utime": state.utime, "t": (state.utime - self.first_utime) / 1e6,
                 "poses": _finite_list(poses), "point": _finite_list(point), "target": tgt,
                 "target_orientation": tgt_q, "readout": readout, "dropped": self.skipped}
        self.composed += 1
        self.outbox.publish("frame", json.dumps(frame, allow_nan=False))


def make_handler(page, outbox, stats):
    page_bytes = page.encode("utf-8")

    class Handler(BaseHTTPRequestHandler):
        protocol_version = "HTTP/1.1"

        def log_message(self, *args):
            pass

        def _send(self, code, body, ctype):
            self.send_response(code)
            self.send_header("Content-Type", ctype)
            self.send_header("Content-Length", str(len(body)))
            self.send_header("Cache-Control", "no-store")
            self.end_headers()
            self.wfile.write(body)

        def do_GET(self):
            path = self.path.split("?", 1)[0]
            if path in ("/", "/index.html"):
                self._send(200, page_bytes, "text/html; charset=utf-8")
            elif path == "/stats":
                self._send(200, json.dumps(stats()).encode(), "application/json")
            elif path == "/events":
                self.events()
            else:
                self._send(404, b"not found\n", "text/plain")

        def events(self):
            self.send_response(200)
            self.send_header("Content-Type", "text/event-stream")
            self.send_header("Cache-Control", "no-store")
            self.send_header("Connection", "close")
            self.end_headers()
            self.close_connection = True
            seen, sent_robot = 0, None
            try:
                while True:
                    version, robot, frame, problem, closed = outbox.wait(seen, KEEPALIVE_S)
                    if closed:
                        return
                    out = []
                    if robot is not None and robot[0] != sent_robot:
                        out.append(f"event: robot\ndata: {robot[1]}\n\n")
                        sent_robot = robot[0]
                    if frame is not None and frame[0] > seen:
                        out.append(f"event: frame\ndata: {frame[1]}\n\n")
                    if problem is not None and problem[0] > seen:
                        out.append(f"event: problem\ndata: {problem[1]}\n\n")
                    if not out:
                        out.append(": keepalive\n\n")
                    seen = version
                    self.wfile.write("".join(out).encode("utf-8"))
                    self.wfile.flush()
            except (BrokenPipeError, ConnectionResetError):
                return

    return Handler


def serve(lcm_url=None, prefix="", port=8765, robot=None, max_rate=60.0):
    import lcm
    if max_rate <= 0:
        raise ToolError("--max-rate must be positive")
    types = import_types()
    if robot is not None:
        RobotModel.load(robot)   # fail now on a bad file
    try:
        lc = lcm.LCM(lcm_url) if lcm_url else lcm.LCM()
    except (RuntimeError, IOError, OSError) as e:
        raise ToolError(f"cannot start LCM ({lcm_url or 'default URL'}): {e}", code=1)
    slots, outbox = Slots(), Outbox()
    composer = Composer(slots, outbox, types, robot, max_rate)
    for name in CHANNELS:
        lc.subscribe(prefix + name, lambda _ch, data, name=name: slots.put(name, data))

    def stats():
        return {"received": dict(slots.received), "composed": composer.composed, "skipped": composer.skipped,
                "robot": composer.robot_key[0] if composer.robot_key else None, "error": composer.error}

    page = render_page({"version": 1, "live": {"events": "/events"}, "logs": []}, "hdrac view: live")
    try:
        server = ThreadingHTTPServer(("127.0.0.1", port), make_handler(page, outbox, stats))
    except OSError as e:
        raise ToolError(f"cannot listen on 127.0.0.1:{port}: {e.strerror or e}", code=1)
    server.daemon_threads = True
    stop = threading.Event()

    def lcm_loop():
        while not stop.is_set():
            lc.handle_timeout(200)

    threads = [threading.Thread(target=lcm_loop, name="lcm", daemon=True), composer,
               threading.Thread(target=server.serve_forever, name="http", daemon=True)]
    for t in threads:
        t.start()
    url = f"http://127.0.0.1:{server.server_address[1]}/"
    print(f"hdrac view: live on {url} (channels {prefix}HDRAC_STATE, {prefix}HDRAC_STATUS, {prefix}HDRAC_TARGET; "
          f"Ctrl-C stops)", flush=True)

    def on_signal(*_):
        stop.set()
    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        while not stop.wait(0.5):
            pass
    finally:
        for s, h in old.items():
            signal.signal(s, h)
        composer.stop.set()
        outbox.close()
        server.shutdown()
        server.server_close()
    return 0
