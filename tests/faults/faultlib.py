"""Shared pieces of the fault tests: daemons and a logger as child processes (tools/hdrac_tools/harness.py,
the launcher's own), the log read back, checks.

Every test runs inside tests/netns-run (a private network namespace) with its own LCM port; the
environment gives HDRAC_BUILD_DIR, HDRAC_SOURCE_DIR and HDRAC_PORT.
"""
import hashlib
import json
import math
import os
import shutil
import re
import signal
import sys
import tempfile
import time
import xml.etree.ElementTree as ET

BUILD = os.environ.get("HDRAC_BUILD_DIR", "build")
SOURCE = os.environ.get("HDRAC_SOURCE_DIR", os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
PORT = int(os.environ.get("HDRAC_PORT", "17800"))
HERE = os.path.dirname(os.path.abspath(__file__))

sys.path.insert(0, os.path.join(BUILD, "lcmtypes"))
sys.path.insert(0, os.path.join(SOURCE, "tools"))
sys.path.insert(0, os.path.join(SOURCE, "tests", "support"))
import lcm  # noqa: E402
import rtevidence  # noqa: E402
from rtevidence import bound, mono_of_wall_us  # noqa: E402,F401  (for the tests: a check's bound and window)
from hdrac_tools import channels as CH  # noqa: E402
from hdrac_tools import harness  # noqa: E402
from hdrac_tools.harness import socket_stats  # noqa: E402
from hdrac import (config_t, controller_status_t, joint_state_t, joint_torque_t, plant_status_t)  # noqa: E402

FLAG_BRAKING, FLAG_TORQUE_CLIPPED, FLAG_CMD_REJECTED, FLAG_RESEND, FLAG_FAULT = (
    joint_state_t.FLAG_BRAKING, joint_state_t.FLAG_TORQUE_CLIPPED, joint_state_t.FLAG_CMD_REJECTED,
    joint_state_t.FLAG_RESEND, joint_state_t.FLAG_FAULT)
FAULT_STALE_STATE = controller_status_t.FAULT_STALE_STATE
TYPES = {CH.STATE: joint_state_t, CH.COMMAND: joint_torque_t, CH.STATUS: controller_status_t,
         CH.PLANT_STATUS: plant_status_t}


# The kernel caps a socket's receive buffer at net.core.rmem_max (4 MiB here, and not settable inside a
# network namespace); LCM's default, the kernel's 208 KiB default, overflows under the injector's bursts.
RECV_BUF = 4 << 20


def socket_drops(pid, port):
    """Datagrams the kernel dropped on process pid's UDP sockets bound to port (its receive buffer was full
    while the process did not read: /proc/net/udp's drops column); None when it has no such socket."""
    stats = socket_stats(pid, port)
    return None if stats is None else stats[1]


def url(port=PORT, ttl=0, group="239.255.76.67", recv_buf=RECV_BUF):
    u = f"udpm://{group}:{port}?ttl={ttl}"
    return u + f"&recv_buf_size={recv_buf}" if recv_buf else u


def scenario(name):
    return os.path.join(SOURCE, "scenarios", name) if "/" not in name else name


def torque_limits():
    """Peak joint torques of robot/puma560.urdf, N m (joint 1..6)."""
    root = ET.parse(os.path.join(SOURCE, "robot", "puma560.urdf")).getroot()
    out = []
    for j in root.iter("joint"):
        lim = j.find("limit")
        if j.get("type") in ("revolute", "continuous") and lim is not None:
            out.append(float(lim.get("effort")))
    assert len(out) == 6, out
    return out


class Failures:
    """The checks and figures of one fault test. check(ok, what, bound=bound(bound_ms, value_ms, (t0, t1)))
    marks a wall-clock bound (CLOCK_MONOTONIC window; mono_of_wall_us converts log times), whose failure
    tests/rt-evidence holds to the bound plus the machine's stalls in the window; any other failed check
    fails the test."""

    def __init__(self, name):
        self.name, self.figures = name, {}
        self.log = rtevidence.CheckLog()
        self.items = self.log.failures

    def check(self, ok, what, bound=None):
        return self.log.check(ok, what, bound)

    def delivered(self, done, expected, period_ms, window, what):
        """rtevidence.CheckLog.delivered: convergence is judged only on a run that delivered its periods."""
        return self.log.delivered(done, expected, period_ms, window, what)

    def figure(self, key, value):
        self.figures[key] = value
        print(f"figure {key} = {value}", flush=True)

    def finish(self):
        out = os.environ.get("HDRAC_FAULT_FIGURES")
        if out:
            with open(out, "a") as f:
                f.write(json.dumps({"test": self.name, "figures": self.figures, "failures": self.items}) + "\n")
        status = self.log.finish_status()
        if self.items:
            print(f"{self.name}: {len(self.items)} check(s) failed:", *self.items, sep="\n  ", flush=True)
        elif status == 0:
            print(f"{self.name}: all checks passed", flush=True)
        for d in _MADE:
            if status == 0 and not self.items:
                shutil.rmtree(d, ignore_errors=True)
            else:
                print(f"{self.name}: its logs and outputs are kept in {d}", flush=True)
        sys.exit(status)


class Proc(harness.Child):
    """A child process, started at once; its output goes to a file that the test prints when it fails."""

    def __init__(self, name, argv, workdir, env=None, netns=None, priority=None):
        super().__init__(name, argv, priority=priority, env=env, netns=netns,
                         output=os.path.join(workdir, f"{name}.{int(time.monotonic() * 1e6)}.out"))
        self.start()

    def stop(self, sig=signal.SIGTERM, timeout=5.0):
        """Signals it (if still running), waits, and returns its exit code (negative: the signal)."""
        super().stop(sig, timeout)
        return self.wait()


def daemon_argv(which, mode, lcm_url, scen, sets=(), prefix=""):
    return harness.daemon_argv(which, scenario(scen), sets, mode, lcm_url, prefix)


def logger(workdir, lcm_url, log, prefix="", channels=None, netns=None, name="logger", kind="hdrac", realtime=False):
    """The run's logger, under the launcher's priority policy; hdrac-logger writes its counts to
    LOG.stats.json (logger_stats)."""
    stats = log + ".stats.json" if kind == "hdrac" else None
    spec = harness.logger_child(kind, lcm_url, log, prefix, channels, stats, quiet=False, realtime=realtime, name=name)
    p = Proc(name, spec.argv, workdir, netns=netns, priority=spec.priority)
    p.ready, p.ready_what = spec.ready, spec.ready_what
    p.kind, p.stats_path = kind, stats
    return p


class ConfigWatch:
    """Hears HDRAC_CONFIG (any prefix) on lcm_url: which (channel, source) published one."""

    def __init__(self, lcm_url):
        self.lc = lcm.LCM(lcm_url)
        self.heard = set()
        self.lc.subscribe(".*" + CH.CONFIG, self._on)

    def _on(self, channel, data):
        try:
            self.heard.add((channel, config_t.decode(data).source))
        except ValueError:
            pass

    def saw(self, channel, source):
        while self.lc.handle_timeout(0) > 0:
            pass
        return (channel, source) in self.heard


def start_controller(name, argv, workdir, lcm_url, prefix="", netns=None, port=None):
    """Starts a controller and waits until it is up as the launcher does: its socket bound and its first
    HDRAC_CONFIG heard (published once its subscriptions are in place). From another network namespace it
    cannot be heard: there, LCM_SETTLE_S after its socket is bound."""
    if netns:
        return up(Proc(name, argv, workdir, netns=netns), port)
    watch = ConfigWatch(lcm_url)  # before the controller starts, to hear its first configuration
    p = Proc(name, argv, workdir)
    p.ready, p.ready_what = (lambda: watch.saw(prefix + CH.CONFIG, "controller")), "published its HDRAC_CONFIG"
    return up(p, port)


def up(proc, port=None, timeout=10.0):
    """Waits until proc is up (as the launcher waits for each child: its socket bound and its sign of a
    subscription, harness.wait_listening); fails loudly."""
    failure = harness.wait_listening(proc, port or PORT, timeout)
    if failure or not proc.alive():
        sys.exit(f"{failure or proc.name + ' died while starting'}:\n{proc.output()[-2000:]}")
    return proc


def stop_all(daemons, loggers, port=None):
    """The launcher's stop: daemons in the order given (plant first), then each logger once its socket
    queue is empty. Returns the daemons' exit codes."""
    for msg in harness.stop_all(daemons, loggers, port or PORT):
        print(f"note: {msg}", flush=True)
    return [d.wait() for d in daemons]


def logger_stats(proc):
    """hdrac-logger's summary (dropped, channels with their seq gaps and repeats), None for lcm-logger."""
    return harness.logger_stats(proc.stats_path) if getattr(proc, "stats_path", None) else None


class Event:
    __slots__ = ("channel", "utime", "data", "msg")

    def __init__(self, channel, utime, data):
        self.channel, self.utime, self.data, self.msg = channel, utime, data, None


def read_log(path, prefix=""):
    """All events of a log; .msg is decoded for the known types when decodable (else None)."""
    out = []
    for e in lcm.EventLog(path, "r"):
        ev = Event(e.channel, e.timestamp, e.data)
        name = e.channel[len(prefix):] if e.channel.startswith(prefix) else e.channel
        T = TYPES.get(name)
        if T is not None:
            try:
                ev.msg = T.decode(e.data)
            except Exception:
                ev.msg = None
        out.append(ev)
    return out


def sha1(b):
    return hashlib.sha1(b).hexdigest()


def genuine(events, channel, injected=frozenset()):
    """Decoded messages on `channel` whose payload the injector did not send."""
    return [e for e in events if e.channel == channel and e.msg is not None and sha1(e.data) not in injected]


def seq_gaps(seqs):
    """(gaps, missing): places where seq jumps forward by more than one, and the states missing there."""
    gaps = missing = 0
    for a, b in zip(seqs, seqs[1:]):
        if b > a + 1:
            gaps += 1
            missing += b - a - 1
    return gaps, missing


def logger_drops(proc):
    """Messages the logger says it dropped: hdrac-logger's count (ring, oversize, write, socket); lcm-logger's
    'dropped' lines (which cover only its disk queue, not LCM's queue of 30). -1: hdrac-logger wrote no
    summary."""
    if getattr(proc, "kind", None) == "hdrac":
        st = logger_stats(proc)
        return st["dropped"]["total"] if st else -1
    n = 0
    for m in re.finditer(r"[Dd]ropp?ed\D{0,40}?(\d+)", proc.output()):
        n += int(m.group(1))
    return n


def wait_for(pred, timeout, step=0.01):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pred():
            return True
        time.sleep(step)
    return pred()


class Listener:
    """An LCM subscriber in this process (for live observation; the log is the record)."""

    def __init__(self, lcm_url, prefix=""):
        self.lc = lcm.LCM(lcm_url)
        self.prefix = prefix
        self.states = []     # (mono, msg)
        self.commands = []
        self.statuses = []
        self.lc.subscribe(re.escape(prefix) + CH.STATE, lambda c, d: self._on(self.states, joint_state_t, d))
        self.lc.subscribe(re.escape(prefix) + CH.COMMAND, lambda c, d: self._on(self.commands, joint_torque_t, d))
        self.lc.subscribe(re.escape(prefix) + CH.STATUS, lambda c, d: self._on(self.statuses, controller_status_t, d))

    @staticmethod
    def _on(lst, T, d):
        try:
            lst.append((time.monotonic(), T.decode(d)))
        except Exception:
            pass

    def pump(self, seconds):
        end = time.monotonic() + seconds
        while True:
            left = end - time.monotonic()
            if left <= 0:
                break
            self.lc.handle_timeout(max(1, int(left * 1000)))
        while self.lc.handle_timeout(0) > 0:
            pass


_MADE = []  # the work directories workdir() created: removed when the test passes, kept when it fails


def workdir(name):
    d = os.environ.get("HDRAC_FAULT_WORKDIR")
    if not d:
        d = tempfile.mkdtemp(prefix=f"hdrac-{name}-")
        _MADE.append(d)
    os.makedirs(d, exist_ok=True)
    return d


def finite_within(cmds, limits):
    """(non-finite count, beyond-limit count, max |tau_i|/limit_i) over joint_torque_t messages."""
    nonfinite = beyond = 0
    worst = 0.0
    for c in cmds:
        m = c.msg if hasattr(c, "msg") else c
        for i, t in enumerate(m.torque[:6]):
            if not math.isfinite(t):
                nonfinite += 1
                continue
            worst = max(worst, abs(t) / limits[i])
            if abs(t) > limits[i]:
                beyond += 1
    return nonfinite, beyond, worst
