"""tools/hdrac view --live: the 3D page on http://127.0.0.1:PORT/, fed by a running launch over LCM.

Three threads and the HTTP server's, none of which can hold up another's input:
- the bus thread only copies each message into a latest-wins slot per channel (no decoding, no queue); it
  reads the bus on a socket of its own (busrecv), which rejects garbage datagrams that crash LCM's Python;
- the composer wakes for a new state at most max_rate times a second, decodes the newest state, status,
  target and configuration, runs the robot model and leaves one frame in a latest-wins outbox;
- each page gets the newest frame pushed as a Server-Sent Event, and acknowledges each one it has put in its
  scene (POST /ack); the server sends a page a frame only while fewer than WINDOW of its frames are
  unacknowledged, so frames never pile up in a socket or a browser queue that a slow page cannot drain.
A state that arrives before the composer took the previous one replaces it (counted as skipped). It only
listens: it never publishes on LCM.
"""
import json
import math
import os
import select
import signal
import sys
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

from . import busrecv, channels
from .paths import ToolError, import_types
from .robotmodel import RobotModel, quaternions, urdf_of_config
from .viewpage import follows_path, render_page, robot_description

CHANNELS = (channels.STATE, channels.STATUS, channels.TARGET, channels.CONFIG)
WINDOW = 3               # frames a page may have unacknowledged
KEEPALIVE_S = 10.0       # a comment on an idle event stream this often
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
            if name == channels.STATE:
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
        self.clients = 0
        self.in_flight = {}      # page -> frames sent, not yet acknowledged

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

    def new_client(self):
        with self.cond:
            self.clients += 1
            self.in_flight[self.clients] = 0
            return self.clients

    def drop_client(self, client):
        with self.cond:
            self.in_flight.pop(client, None)

    def ack(self, client):
        with self.cond:
            if client not in self.in_flight:
                return False
            self.in_flight[client] = max(0, self.in_flight[client] - 1)
            self.cond.notify_all()
            return True

    def next_for(self, client, seen, robot_sent, timeout):
        """Waits until there is something for the page: a robot it has not had, a problem, or a frame newer
        than `seen` while its window has room (taken here). Returns (version, [(event, json text)])."""
        def ready():
            return (self.closed or (self.robot is not None and self.robot[0] != robot_sent)
                    or (self.problem is not None and self.problem[0] > seen)
                    or (self.frame is not None and self.frame[0] > seen and self.in_flight[client] < WINDOW))
        with self.cond:
            self.cond.wait_for(ready, timeout)
            out = []
            if self.robot is not None and self.robot[0] != robot_sent:
                out.append(("robot", self.robot))
            if self.problem is not None and self.problem[0] > seen:
                out.append(("problem", self.problem))
            if self.frame is not None and self.frame[0] > seen and self.in_flight[client] < WINDOW:
                out.append(("frame", self.frame))
                self.in_flight[client] += 1
            return max([seen] + [v for kind, (v, _) in out if kind != "robot"]), out

    def close(self):
        with self.cond:
            self.closed = True
            self.cond.notify_all()


class Undecodable(busrecv.Decoder):
    """busrecv.Decoder shared by the bus thread (payloads of another type's fingerprint, never put in a slot)
    and the composer (payloads of the channel's fingerprint that do not decode); each channel named on stderr
    the first time."""

    def __init__(self):
        super().__init__()
        self.lock = threading.Lock()

    def count(self, channel):
        with self.lock:
            n = self.undecodable[channel] = self.undecodable.get(channel, 0) + 1
        if n == 1:
            print(f"hdrac view: an undecodable payload on {channel} (ignored; /stats counts them)",
                  file=sys.stderr, flush=True)

    def decode(self, cls, channel, data):
        try:
            return cls.decode(data)
        except busrecv.DECODE_ERRORS:
            self.count(channel)
            return None

    def counts(self):
        with self.lock:
            return dict(self.undecodable)


class Composer(threading.Thread):
    def __init__(self, slots, outbox, types, robot_path, max_rate, undecodable=None, prefix=""):
        super().__init__(name="composer", daemon=True)
        self.slots, self.outbox, self.types = slots, outbox, types
        self.undecodable, self.prefix = undecodable or Undecodable(), prefix
        self.fixed_robot = robot_path
        self.min_interval = 1.0 / max_rate
        self.stop = threading.Event()
        self.model = None
        self.robot_key = None
        self.first_utime = None
        self.follows = False      # the run follows a trajectory (its configuration has one, or x_d has moved)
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
            except Exception as e:  # a message that decodes but cannot be drawn: said, and the next one tried
                text = (str(e) if isinstance(e, ToolError)
                        else f"a message that cannot be drawn ({type(e).__name__}: {e})")
                if text != self.error:
                    self.error = text
                    print(f"hdrac view: {text}", file=sys.stderr, flush=True)
                    self.outbox.publish("problem", json.dumps({"error": text}))
            next_at = max(next_at + self.min_interval, time.monotonic())
            delay = next_at - time.monotonic()
            if delay > 0:
                self.stop.wait(delay)

    def _decode(self, raw, name):
        data = raw.get(name)
        if data is None:
            return None
        return self.undecodable.decode(getattr(self.types, channels.TYPES[name]), self.prefix + name, data)

    def _ensure_robot(self, raw, state):
        if raw.get(channels.CONFIG) is not self._config[0]:
            config = self._decode(raw, channels.CONFIG)
            try:
                desc = json.loads(config.text) if config is not None else {}
            except ValueError:
                desc = {}
            self._config = (raw.get(channels.CONFIG), desc if isinstance(desc, dict) else {})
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
        self.follows = False
        robot = robot_description(self.model)
        robot["task"] = ctl.get("task", "position")
        self.outbox.publish("robot", json.dumps({"label": label, "robot": robot}, allow_nan=False))
        return True

    def compose(self, raw):
        state = self._decode(raw, channels.STATE)
        if state is None or not self._ensure_robot(raw, state):
            return
        self.last = (state.utime, state.seq)
        if self.first_utime is None:
            self.first_utime = state.utime if state.utime >= REALTIME_UTIME_FLOOR else 0
        pos, rot, wrist = self.model.matrices(list(state.position))
        poses = [c for p, q in zip(pos.tolist(), quaternions(rot).tolist()) for c in p + q]
        status = self._decode(raw, channels.STATUS)
        target = self._decode(raw, channels.TARGET)
        pose_task = status is not None and getattr(status, "task", "") == "pose"
        point = pos[-1] if pose_task else wrist
        readout = {}
        tgt = tgt_q = desired = desired_q = None
        if status is not None:
            g = lambda name: _finite(getattr(status, name, None))  # noqa: E731
            readout = {"err": g("position_error"), "oerr": g("orientation_error"), "sigma": g("sigma_min"),
                       "rho": g("rho"), "rho_r": g("rho_r"), "N": g("sing_N"),
                       "faults": int(getattr(status, "faults", 0) or 0),
                       "tau": _finite_list(getattr(status, "torque_command", []))}
            tgt = _finite_list(getattr(status, "target_position", []))
            xd = list(getattr(status, "desired_position", []) or [])
            # a trajectory's set-point: the run's configuration has one, or x_d has moved; from then on
            self.follows = len(xd) == 3 and (self.follows or follows_path(self._config[1]) or any(
                v != 0 for v in getattr(status, "desired_velocity", []) or []))
            if self.follows:
                desired = _finite_list(xd)
            if pose_task:
                tgt_q = _finite_list(getattr(status, "target_orientation", []))
                qd = list(getattr(status, "desired_orientation", []) or [])
                if self.follows and len(qd) == 4:
                    desired_q = _finite_list(qd)
        elif target is not None:
            tgt = _finite_list(target.position)
        frame = {"seq": state.seq, "utime": state.utime, "t": (state.utime - self.first_utime) / 1e6,
                 "poses": _finite_list(poses), "point": _finite_list(point), "target": tgt,
                 "target_orientation": tgt_q, "desired": desired, "desired_orientation": desired_q, "readout": readout, "dropped": self.skipped,
                 "composed_ms": time.time() * 1000}
        self.composed += 1
        self.outbox.publish("frame", json.dumps(frame, allow_nan=False))


def make_handler(page, outbox, stats):
    page_bytes = page.encode("utf-8")

    class Handler(BaseHTTPRequestHandler):
        protocol_version = "HTTP/1.1"
        disable_nagle_algorithm = True   # headers and body go out at once, not 40 ms apart (delayed ACK)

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
            path, _, query = self.path.partition("?")
            try:
                if path in ("/", "/index.html"):
                    self._send(200, page_bytes, "text/html; charset=utf-8")
                elif path == "/stats":
                    self._send(200, json.dumps(stats()).encode(), "application/json")
                elif path == "/events":
                    self.events()
                else:
                    self._send(404, b"not found\n", "text/plain")
            except (BrokenPipeError, ConnectionResetError):
                self.close_connection = True

        def do_POST(self):
            path, _, query = self.path.partition("?")
            if path != "/ack":
                return self._send(404, b"not found\n", "text/plain")
            try:
                client = int(dict(kv.partition("=")[::2] for kv in query.split("&") if kv).get("client", ""))
            except ValueError:
                return self._send(400, b"client is an integer\n", "text/plain")
            self._send(200 if outbox.ack(client) else 410, b"", "text/plain")

        def events(self):
            self.send_response(200)
            self.send_header("Content-Type", "text/event-stream")
            self.send_header("Cache-Control", "no-store")
            self.send_header("Connection", "close")
            self.end_headers()
            self.close_connection = True
            client = outbox.new_client()
            seen, robot_sent = 0, None
            try:
                self.wfile.write(f"event: hello\ndata: {{\"client\": {client}}}\n\n".encode())
                self.wfile.flush()
                while not outbox.closed:
                    seen, events = outbox.next_for(client, seen, robot_sent, KEEPALIVE_S)
                    text = "".join(f"event: {kind}\ndata: {body}\n\n" for kind, (_, body) in events)
                    robot_sent = next((v for kind, (v, _) in events if kind == "robot"), robot_sent)
                    self.wfile.write((text or ": keepalive\n\n").encode("utf-8"))
                    self.wfile.flush()
            finally:
                outbox.drop_client(client)

    return Handler


def serve(lcm_url=None, prefix="", port=8765, robot=None, max_rate=60.0):
    if max_rate <= 0:
        raise ToolError("--max-rate must be positive")
    types = import_types()
    if robot is not None:
        RobotModel.load(robot)   # fail now on a bad file
    url_in = lcm_url or os.environ.get("LCM_DEFAULT_URL") or busrecv.DEFAULT_URL
    try:
        bus = busrecv.BusReceiver(url_in, accept={prefix + name for name in CHANNELS})
    except (OSError, ValueError) as e:
        raise ToolError(f"cannot listen on {url_in}: {e}", code=1)
    slots, outbox, undecodable = Slots(), Outbox(), Undecodable()
    composer = Composer(slots, outbox, types, robot, max_rate, undecodable, prefix)
    n_prefix = len(prefix)
    fingerprints = {prefix + name: getattr(types, channels.TYPES[name])._get_packed_fingerprint() for name in CHANNELS}

    def stats():
        return {"received": dict(slots.received), "composed": composer.composed, "skipped": composer.skipped,
                "robot": composer.robot_key[0] if composer.robot_key else None, "error": composer.error,
                "undecodable": undecodable.counts()}

    def on_message(channel, data):
        if data[:8] != fingerprints[channel]:  # another type's payload: it never replaces the last good one
            undecodable.count(channel)
            return
        slots.put(channel[n_prefix:], data)

    page = render_page({"version": 1, "live": {"events": "/events", "ack": "/ack"}, "logs": []}, "hdrac view: live")
    try:
        server = ThreadingHTTPServer(("127.0.0.1", port), make_handler(page, outbox, stats))
    except OSError as e:
        raise ToolError(f"cannot listen on 127.0.0.1:{port}: {e.strerror or e}", code=1)
    server.daemon_threads = True
    stop = threading.Event()

    def bus_loop():
        while not stop.is_set():
            if select.select([bus], [], [], 0.2)[0]:
                bus.receive(on_message)

    threads = [threading.Thread(target=bus_loop, name="bus", daemon=True), composer,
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
        stop.set()
        threads[0].join(1.0)
        bus.close()
        heard = undecodable.summary()
        if heard:
            print(f"hdrac view: {heard}", file=sys.stderr, flush=True)
    return 0
