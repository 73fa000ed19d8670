"""tools/hdrac launch: the plant, the controller and lcm-logger for one scenario run.

Order: the logger starts first and the plant last, each once the previous one listens on the LCM port, so
the log holds every message and the plant's first state finds the controller subscribed. The launcher
watches HDRAC_STATE itself: in lockstep it stops the run when the state's utime (simulation time) reaches
the duration; in real time after the duration in wall seconds from the first state. Stopping goes plant
(the clock) first, then the controller, then - once their last messages are in - the logger.
"""
import argparse
import ctypes
import os
import re
import shlex
import signal
import subprocess
import sys
import time
import urllib.parse

import yaml

from .paths import ToolError, build_program, import_types, lcm_bin

DEFAULT_LCM_URL = "udpm://239.255.76.67:7667?ttl=0"
# The logger's UDP receive buffer (the kernel caps it at net.core.rmem_max): at the default 208 KiB a
# logger starved of CPU for a few ms drops messages of a lockstep run going at thousands of ticks/s.
LOGGER_RECV_BUF = 8 << 20
STOP_TIMEOUT_S = 5.0
LOGGER_DRAIN_S = 0.1
LOGGER_DRAIN_TIMEOUT_S = 20.0
POLL_MS = 20
# The launcher's failure message when the log lacks messages it received itself (run_retrying_starved).
LOGGER_STARVED = "lcm-logger fell behind"

SCHEMES = ("rac", "darac", "drrac", "hdrac")
VARIANTS = ("dddlsm", "svd", "dlsm")
TASKS = ("position", "pose")
DAMPINGS = ("rho1", "rho2", "rho3", "rho4")
ACTUATORS = {
    "ideal": ("plant.enforce_torque_limits=false", "controller.limits=ignore"),
    "real": ("plant.enforce_torque_limits=true", "plant.torque_limit_action=clip", "controller.limits=scale"),
}


def parser():
    p = argparse.ArgumentParser(
        prog="hdrac launch",
        description="Run one scenario: hdrac-plant, hdrac-controller and lcm-logger over LCM, for the "
                    "scenario's duration; flags override the scenario file.")
    p.add_argument("scenario", metavar="SCENARIO.yaml")
    p.add_argument("--scheme", choices=SCHEMES)
    p.add_argument("--variant", choices=VARIANTS)
    p.add_argument("--task", choices=TASKS)
    p.add_argument("--damping", choices=DAMPINGS)
    p.add_argument("--actuators", choices=ACTUATORS,
                   help="ideal: the paper's ideal actuators (the plant applies any torque, the controller runs "
                        "the paper's law: plant.enforce_torque_limits=false, controller.limits=ignore); real: "
                        "the plant clips every torque at the URDF's effort (counted) and the controller runs "
                        "the limit-aware law (plant.enforce_torque_limits=true, plant.torque_limit_action=clip, "
                        "controller.limits=scale). Default: as the scenario says. --set comes after it, so "
                        "'--actuators real --set controller.limits=ignore' is the paper's law on clipping drives")
    p.add_argument("--rate", type=float, metavar="HZ", help="control rate; sets controller.period = 1/HZ")
    p.add_argument("--duration", type=float, metavar="S",
                   help="simulated seconds (lockstep) or wall seconds (real time)")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--lockstep", dest="realtime", action="store_false", help="(default)")
    mode.add_argument("--realtime", dest="realtime", action="store_true")
    p.set_defaults(realtime=False)
    p.add_argument("--lockstep-rate", type=float, default=600.0, metavar="HZ",
                   help="lockstep: at most HZ periods per wall second (plant.lockstep_max_rate; default 600, "
                        "0: as fast as the pair goes). lcm-logger keeps at most 30 messages queued per "
                        "subscription and drops the rest silently when it falls behind; unpaced on a busy "
                        "2-core machine it lost messages in about half the runs, at 600 in none. The states "
                        "do not depend on it")
    p.add_argument("--log", metavar="FILE",
                   help="default out/<name>-<scheme>[-<variant>][-<task>][-<damping>][-realtime].lcmlog")
    p.add_argument("--lcm-url", metavar="URL",
                   help=f"default $LCM_DEFAULT_URL, else {DEFAULT_LCM_URL}")
    p.add_argument("--channel-prefix", metavar="P", default="")
    p.add_argument("--grace", type=float, default=1.0, metavar="S",
                   help="when a child dies, the others run on this long before they are stopped (default 1)")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                   help="any scenario key, passed to both daemons (repeatable; after the flags above)")
    p.add_argument("--startup-timeout", type=float, default=10.0, metavar="S",
                   help="longest wait for a child to listen and for the first HDRAC_STATE (default 10)")
    p.add_argument("--stall-timeout", type=float, default=10.0, metavar="S",
                   help="lockstep: fail when simulation time stops advancing this long (default 10)")
    p.add_argument("-q", "--quiet", action="store_true")
    return p


# --- configuration ---------------------------------------------------------------------------------------
def _yaml_scalar(text):
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError:
        return text


def _get(data, path):
    node = data
    for key in path.split("."):
        if not isinstance(node, dict) or key not in node:
            return None
        node = node[key]
    return node


def overrides(args):
    sets = list(ACTUATORS[args.actuators]) if args.actuators else []
    for key, value in (("controller.scheme", args.scheme), ("controller.variant", args.variant),
                       ("controller.task", args.task), ("controller.damping", args.damping)):
        if value is not None:
            sets.append(f"{key}={value}")
    if args.rate is not None:
        if not args.rate > 0:
            raise ToolError("--rate must be positive")
        sets.append(f"controller.period={1.0 / args.rate!r}")
    if args.duration is not None:
        if not args.duration > 0:
            raise ToolError("--duration must be positive")
        sets.append(f"duration={args.duration!r}")
    if not args.realtime:
        if not args.lockstep_rate >= 0:
            raise ToolError("--lockstep-rate must be >= 0")
        sets.append(f"plant.lockstep_max_rate={args.lockstep_rate!r}")
    for s in args.sets:
        if "=" not in s or not s.split("=", 1)[0]:
            raise ToolError(f"--set {s!r}: expected KEY=VALUE")
        sets.append(s)
    return sets


def effective(scenario, sets):
    """The values the launcher itself needs: name, duration, scheme..., with the overrides applied."""
    try:
        with open(scenario) as f:
            data = yaml.safe_load(f)
    except OSError as e:
        raise ToolError(f"{scenario}: {e.strerror}")
    except yaml.YAMLError as e:
        raise ToolError(f"{scenario}: not valid YAML ({str(e).splitlines()[0]})")
    if not isinstance(data, dict):
        raise ToolError(f"{scenario}: expected a mapping of scenario keys")
    eff = {"name": data.get("name") or os.path.splitext(os.path.basename(scenario))[0],
           "duration": data.get("duration", 3.0),
           "scheme": _get(data, "controller.scheme") or "hdrac"}
    for s in sets:
        key, value = s.split("=", 1)
        value = _yaml_scalar(value)
        if key in ("name", "duration"):
            eff[key] = value
        elif key.startswith("controller."):
            eff[key.split(".", 1)[1]] = value
    try:
        eff["duration"] = float(eff["duration"])
    except (TypeError, ValueError):
        raise ToolError(f"{scenario}: duration {eff['duration']!r} is not a number")
    if not eff["duration"] > 0:
        raise ToolError(f"{scenario}: duration must be positive")
    return eff


def default_log(eff, args):
    parts = [str(eff["name"]), str(eff["scheme"])]
    for flag in ("variant", "task", "damping"):
        if getattr(args, flag) is not None:
            parts.append(getattr(args, flag))
    if args.actuators == "real":
        parts.append("real")
    if args.realtime:
        parts.append("realtime")
    return os.path.join("out", "-".join(parts) + ".lcmlog")


# --- LCM ---------------------------------------------------------------------------------------------
def lcm_port(url):
    """The UDP port of a udpm:// URL (LCM's default 7667), else None."""
    u = urllib.parse.urlsplit(url)
    if u.scheme != "udpm":
        return None
    host_port = u.netloc or u.path.split("?")[0]
    if ":" in host_port:
        try:
            return int(host_port.rsplit(":", 1)[1])
        except ValueError:
            return None
    return 7667


def with_recv_buf(url, size=LOGGER_RECV_BUF):
    """url with recv_buf_size=size added, for a udpm:// URL that does not set it."""
    if lcm_port(url) is None or "recv_buf_size=" in url:
        return url
    return url + ("&" if "?" in url else "?") + f"recv_buf_size={size}"


def has_multicast_route():
    """True when /proc/net/route has a default route or one covering 224.0.0.0/4."""
    try:
        with open("/proc/net/route") as f:
            rows = [line.split() for line in f.readlines()[1:]]
    except OSError:
        return True
    for r in rows:
        if len(r) < 8:
            continue
        dest, mask = int(r[1], 16), int(r[7], 16)
        if mask == 0 or (dest & mask) == (0xE0 & mask):  # little-endian hex: first octet in the low byte
            return True
    return False


def open_lcm(url):
    import lcm
    if lcm_port(url) is not None and not has_multicast_route():
        raise ToolError(f"no multicast route: LCM cannot use {url} here. Run inside a private network "
                        f"namespace (tests/netns-run tools/hdrac launch ...), or as root add one: "
                        f"ip route add 224.0.0.0/4 dev lo", code=1)
    try:
        return lcm.LCM(url)
    except RuntimeError as e:
        msg = " ".join(str(e).split())
        hint = " (no multicast route? see tests/netns-run)" if "multicast" in msg or "unreachable" in msg else ""
        raise ToolError(f"cannot create LCM on {url}{hint}: {msg[:200]}", code=1)


def _socket_inodes(pid):
    out = set()
    try:
        for fd in os.listdir(f"/proc/{pid}/fd"):
            try:
                link = os.readlink(f"/proc/{pid}/fd/{fd}")
            except OSError:
                continue
            if link.startswith("socket:["):
                out.add(link[8:-1])
    except OSError:
        pass
    return out


def _udp_sockets_on_port(port):
    """inode -> (rx_queue bytes, drops) of every UDP socket bound to port (this network namespace)."""
    out = {}
    for table in ("/proc/net/udp", "/proc/net/udp6"):
        try:
            with open(table) as f:
                for line in f.readlines()[1:]:
                    cols = line.split()
                    if len(cols) > 12 and int(cols[1].rsplit(":", 1)[1], 16) == port:
                        out[cols[9]] = (int(cols[4].split(":")[1], 16), int(cols[12]))
        except (OSError, ValueError):
            continue
    return out


def socket_stats(pid, port):
    """(rx_queue bytes, drops) summed over the sockets of process pid bound to port; None if it has none."""
    mine = _socket_inodes(pid)
    stats = [v for inode, v in _udp_sockets_on_port(port).items() if inode in mine]
    if not stats:
        return None
    return sum(v[0] for v in stats), sum(v[1] for v in stats)


def listening(pid, port):
    """True when process pid has a UDP socket bound to port (LCM binds it on the first subscribe)."""
    return socket_stats(pid, port) is not None


# --- children ----------------------------------------------------------------------------------------
# lcm-logger's scheduling when the launcher may raise it (root): SCHED_FIFO at the lowest real-time
# priority (below a real-time controller), else nice -10. At normal priority, on a busy machine, lcm-logger
# falls behind a lockstep run (thousands of messages a second) and LCM drops messages inside it silently.
LOGGER_FIFO_PRIORITY = 1
LOGGER_NICE = -10


def _child_setup(boost=False):
    os.setsid()
    if boost:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(LOGGER_FIFO_PRIORITY))
        except OSError:
            try:
                os.setpriority(os.PRIO_PROCESS, 0, LOGGER_NICE)
            except OSError:
                pass
    try:  # the child gets SIGTERM if the launcher dies without stopping it
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def describe_status(code):
    if code is None:
        return "running"
    if code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exited with status {code}"


class Child:
    def __init__(self, name, argv, boost=False):
        self.name, self.argv, self.boost = name, argv, boost
        self.proc = None
        self.stopping = False

    def start(self):
        try:
            self.proc = subprocess.Popen(self.argv, preexec_fn=lambda: _child_setup(self.boost),
                                         stdin=subprocess.DEVNULL)
        except OSError as e:
            raise ToolError(f"cannot start the {self.name} ({self.argv[0]}): {e.strerror}", code=1)

    @property
    def pid(self):
        return self.proc.pid

    def poll(self):
        return self.proc.poll() if self.proc else None

    def stop(self, sig=signal.SIGTERM, timeout=STOP_TIMEOUT_S):
        """Signals the child and waits; returns a failure message or None."""
        if self.proc is None or (self.proc.poll() is not None and not self.stopping):
            return None  # never started, or died on its own: the supervisor reported it
        self.stopping = True
        if self.proc.poll() is None:
            try:
                self.proc.send_signal(sig)
            except ProcessLookupError:
                pass
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
                return f"{self.name} did not stop within {timeout:g} s of {sig.name}; killed"
        code = self.proc.returncode
        if code not in (0, -sig):
            return f"{self.name} {describe_status(code)} when stopped"
        return None


def program(env_name, default):
    override = os.environ.get(env_name)
    return shlex.split(override) if override else [default]


def commands(args, sets, url, log_path):
    daemon_args = ["--config", args.scenario]
    for s in sets:
        daemon_args += ["--set", s]
    daemon_args += ["--realtime" if args.realtime else "--lockstep", "--lcm-url", url]
    if args.channel_prefix:
        daemon_args += ["--channel-prefix", args.channel_prefix]
    logger = program("HDRAC_LOGGER_BIN", lcm_bin("lcm-logger")) + [
        "-q", "-f", f"--lcm-url={with_recv_buf(url)}", f"--channel={re.escape(args.channel_prefix)}HDRAC_.*", log_path]
    controller = program("HDRAC_CONTROLLER_BIN", build_program("hdrac-controller")) + daemon_args
    plant = program("HDRAC_PLANT_BIN", build_program("hdrac-plant")) + daemon_args
    return logger, controller, plant


class Launch:
    def __init__(self, args):
        self.args = args
        self.say = (lambda *a: None) if args.quiet else (lambda msg: print(f"hdrac launch: {msg}", file=sys.stderr, flush=True))
        self.signalled = None
        self.last_utime = None
        self.states = 0
        self.last_state_wall = None
        self.first_state_wall = None
        self.port = None
        self.seen = {}  # channel -> messages the launcher received since the logger listens
        self.counting = False
        self.undecodable_states = 0

    def on_signal(self, signum, _frame):
        self.signalled = signum

    def on_message(self, channel, data):
        if self.counting:
            self.seen[channel] = self.seen.get(channel, 0) + 1
        if channel == self.state_channel:
            self.on_state(data)

    def on_state(self, data):
        try:
            msg = self.state_type.decode(data)
        except ValueError:  # not a joint_state_t (a foreign or hostile packet): not the plant's clock
            self.undecodable_states += 1
            return
        self.states += 1
        now = time.monotonic()
        if self.last_utime is None or msg.utime != self.last_utime:
            self.last_state_wall = now
        if self.first_state_wall is None:
            self.first_state_wall = now
        self.last_utime = msg.utime

    @staticmethod
    def handle(lc, wait_ms=POLL_MS):
        """Waits up to wait_ms for a message, then handles every message already queued."""
        try:
            n = lc.handle_timeout(wait_ms)
            while n > 0:
                n = lc.handle_timeout(0)
        except OSError:  # EINTR: a signal arrived
            pass

    def pump(self, lc, seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.handle(lc)

    def wait_listening(self, lc, child, port, last):
        """None once child listens on the port; a failure message if it dies first (unless it is the last
        child to start: then the supervisor reports its death, after the grace period)."""
        if port is None:
            self.pump(lc, 0.2)
            return None
        end = time.monotonic() + self.args.startup_timeout
        while time.monotonic() < end:
            if child.poll() is not None:
                return None if last else f"the {child.name} {describe_status(child.poll())} while starting"
            if self.signalled:
                return None
            if listening(child.pid, port):
                return None
            self.handle(lc)
        return f"the {child.name} did not subscribe on LCM port {port} within {self.args.startup_timeout:g} s"

    def run(self):
        args = self.args
        url = args.lcm_url or os.environ.get("LCM_DEFAULT_URL") or DEFAULT_LCM_URL
        sets = overrides(args)
        eff = effective(args.scenario, sets)
        log_path = args.log or default_log(eff, args)
        duration = eff["duration"]
        if args.grace < 0:
            raise ToolError("--grace must not be negative")
        if os.path.dirname(log_path):
            os.makedirs(os.path.dirname(log_path), exist_ok=True)

        self.state_type = import_types().joint_state_t
        lc = open_lcm(with_recv_buf(url))
        self.state_channel = args.channel_prefix + "HDRAC_STATE"
        # No queue limit: the launcher counts every message, to check the log against.
        lc.subscribe(re.escape(args.channel_prefix) + "HDRAC_.*", self.on_message).set_queue_capacity(0)
        port = self.port = lcm_port(url)
        logger_argv, controller_argv, plant_argv = commands(args, sets, url, log_path)
        for argv, what in ((controller_argv, "controller"), (plant_argv, "plant")):
            if os.path.sep in argv[0] and not os.access(argv[0], os.X_OK):
                raise ToolError(f"the {what} {argv[0]} is not built (make build)", code=1)

        mode = "real time" if args.realtime else "lockstep"
        self.say(f"{eff['name']} ({eff['scheme']}, {mode}, {duration:g} s) -> {log_path}")
        children = [Child("logger", logger_argv, boost=True), Child("controller", controller_argv),
                    Child("plant", plant_argv)]
        old = {s: signal.signal(s, self.on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
        failure = None
        wall0 = time.monotonic()
        try:
            for child in children:
                if self.signalled:
                    break
                child.start()
                if child.boost:
                    try:
                        raised = (os.sched_getscheduler(child.pid) == os.SCHED_FIFO
                                  or os.getpriority(os.PRIO_PROCESS, child.pid) == LOGGER_NICE)
                    except OSError:
                        raised = True
                    if not raised:
                        self.say(f"note: not permitted to raise the {child.name}'s priority; on a busy machine "
                                 f"it may fall behind (the launcher checks the log)")
                failure = self.wait_listening(lc, child, port, child is children[-1])
                if failure:
                    break
                if child.name == "logger":
                    self.counting = True
            if not failure and not self.signalled:
                failure = self.supervise(lc, children, duration, wall0)
        finally:
            stop_failures = self.stop_all(lc, children)
            for s, h in old.items():
                signal.signal(s, h)
        if not failure and not stop_failures and os.path.exists(log_path):
            lost = self.missing_from_log(log_path)
            if lost:
                stop_failures.append(lost)
        failure = failure or (stop_failures[0] if stop_failures else None)
        for extra in stop_failures[1:]:
            self.say(extra)
        wall = time.monotonic() - wall0
        if self.signalled and not failure:
            self.say(f"stopped by {signal.Signals(self.signalled).name} after {wall:.1f} s wall; log {log_path}")
            return 0
        if failure:
            print(f"hdrac launch: failed: {failure}; log {log_path}", file=sys.stderr, flush=True)
            return 1
        sim = (self.last_utime or 0) * 1e-6
        what = f"{sim:.3f} s simulated" if not args.realtime else f"{duration:g} s"
        self.say(f"done: {what} in {wall:.1f} s wall, {self.states} states; log {log_path}")
        return 0

    def supervise(self, lc, children, duration, wall0):
        args = self.args
        died = None
        died_at = None
        while True:
            self.handle(lc)
            now = time.monotonic()
            if self.signalled:
                return None
            for child in children:
                code = child.poll()
                if code is not None and not child.stopping and died is None:
                    if code == 0 and child.name == "plant" and self.reached(duration):
                        return None
                    died, died_at = child, now
                    self.say(f"the {child.name} (pid {child.pid}) {describe_status(code)}; "
                             f"the others run on for {args.grace:g} s")
            if died is not None:
                if now - died_at >= args.grace:
                    return f"the {died.name} {describe_status(died.poll())}"
                continue
            if self.first_state_wall is None:
                if now - wall0 > args.startup_timeout:
                    return f"no HDRAC_STATE within {args.startup_timeout:g} s"
                continue
            if self.reached(duration):
                return None
            if not args.realtime:
                if now - self.last_state_wall > args.stall_timeout:
                    return (f"simulation time stuck at {self.last_utime * 1e-6:.3f} s for "
                            f"{args.stall_timeout:g} s (no new HDRAC_STATE)")

    def reached(self, duration):
        if self.first_state_wall is None:
            return False
        if self.args.realtime:
            return time.monotonic() - self.first_state_wall >= duration
        return self.last_utime >= duration * 1e6

    def missing_from_log(self, log_path):
        """A failure message when the log holds fewer messages on a channel than the launcher received."""
        import lcm
        logged = {}
        ev_log = lcm.EventLog(log_path, "r")
        try:
            ev = ev_log.read_next_event()
            while ev is not None:
                logged[ev.channel] = logged.get(ev.channel, 0) + 1
                ev = ev_log.read_next_event()
        except (IOError, OSError, ValueError) as e:
            return f"the log {log_path} is unreadable after {sum(logged.values())} events ({e})"
        finally:
            ev_log.close()
        short = {ch: n - logged.get(ch, 0) for ch, n in sorted(self.seen.items()) if logged.get(ch, 0) < n}
        if not short:
            return None
        detail = ", ".join(f"{ch} {n}" for ch, n in short.items())
        return (f"the log lacks {sum(short.values())} of the {sum(self.seen.values())} messages the launcher "
                f"received ({detail}): {LOGGER_STARVED} (a busy machine) and dropped them")

    def drain_logger(self, lc, logger):
        """Waits until the logger has read everything queued on its socket; returns the socket's drops."""
        if self.port is None:
            self.pump(lc, 3 * LOGGER_DRAIN_S)
            return 0
        end = time.monotonic() + LOGGER_DRAIN_TIMEOUT_S
        quiet = 0
        stats = None
        while time.monotonic() < end and quiet < 3:
            self.pump(lc, LOGGER_DRAIN_S)
            stats = socket_stats(logger.pid, self.port)
            quiet = quiet + 1 if stats is None or stats[0] == 0 else 0
        return stats[1] if stats else 0

    def stop_all(self, lc, children):
        """Plant, then controller, then (after the last messages are in) the logger."""
        failures = []
        by_name = {c.name: c for c in children}
        for name in ("plant", "controller"):
            msg = by_name[name].stop(signal.SIGTERM)
            if msg:
                failures.append(msg)
        logger = by_name["logger"]
        if logger.proc is not None and logger.poll() is None:
            drops = self.drain_logger(lc, logger)
            if drops:
                failures.append(f"the logger's socket dropped {drops} datagrams (the machine was too busy "
                                f"for it): the log is incomplete")
        msg = logger.stop(signal.SIGINT)
        if msg:
            failures.append(msg)
        return failures


def run_retrying_starved(cmd, tries, note, **kwargs):
    """Runs a `tools/hdrac launch ...` command line (subprocess.run, output captured) up to `tries` times
    while its runs fail only because lcm-logger was starved of CPU and lost messages; `note(attempt)` is
    called before each rerun. Returns the last CompletedProcess."""
    for attempt in range(1, tries + 1):
        r = subprocess.run(cmd, capture_output=True, text=True, **kwargs)
        if r.returncode == 0 or LOGGER_STARVED not in r.stderr or attempt == tries:
            return r
        note(attempt)


def main(argv):
    args = parser().parse_args(argv)
    return Launch(args).run()
