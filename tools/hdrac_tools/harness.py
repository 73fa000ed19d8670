"""Starting and stopping the daemon trio (logger, controller, plant): the one place that knows the programs'
command lines, the logger's priority, how to tell that a child listens on LCM, and the order of a stop.
`tools/hdrac launch` runs a scenario with it; the fault tests use the same pieces to kill, stop and restart
daemons mid-run.

Order: a logger first, then the controller, then the plant, each once the one before is up, so the log holds
every message and the plant's first state finds the controller subscribed. Up means its UDP socket is bound
to the LCM port (it shows in /proc/PID/net/udp) and, since LCM binds the socket, runs a self-test round trip
and only then registers the handler, a sign that the subscription is in place: hdrac-logger creates its log
after subscribing, the controller publishes its HDRAC_CONFIG, and lcm-logger (which gives no sign) gets
LCM_SETTLE_S. The plant ends a run itself (`--duration`). A stop goes plant (the clock) first, then the
controller, then - once each logger's socket queue is empty - the loggers (SIGINT).

Logger priority, one policy for both loggers: SCHED_FIFO LOGGER_PRIORITY (20) when permitted - above every
normal process, below the daemons' real-time loops (80) - else nice -10 (LOGGER_NICE).
"""
import ctypes
import json
import os
import select
import shlex
import signal
import subprocess
import time

from . import busrecv
from . import channels as hdrac_channels
from .paths import ToolError, build_program, lcm_bin

DEFAULT_LCM_URL = "udpm://239.255.76.67:7667?ttl=0"
LOGGERS = ("hdrac", "lcm-logger")
LOGGER_PRIORITY = 20
LOGGER_NICE = -10
# The logger's UDP receive buffer (the kernel caps it at net.core.rmem_max): at the default 208 KiB a logger
# kept off the CPU for a few ms overflows it beside a lockstep run going at thousands of ticks/s.
LOGGER_RECV_BUF = 8 << 20
STOP_TIMEOUT_S = 5.0
# A child that gives no sign of its subscription is taken as subscribed this long after its socket is bound
# (LCM's self-test retransmits after 100 ms).
LCM_SETTLE_S = 0.3
LOGGER_DRAIN_S = 0.1
LOGGER_DRAIN_TIMEOUT_S = 20.0


# --- LCM ---------------------------------------------------------------------------------------------
def lcm_port(url):
    """The UDP port of a udpm:// URL (LCM's default 7667), else None."""
    if not url:
        return None
    try:
        return busrecv.parse_url(url)[1]
    except (ValueError, OSError):
        return None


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


def _udp_sockets_on_port(pid, port):
    """inode -> (rx_queue bytes, drops) of every UDP socket bound to port in process pid's network namespace."""
    out = {}
    for table in (f"/proc/{pid}/net/udp", f"/proc/{pid}/net/udp6"):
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
    stats = [v for inode, v in _udp_sockets_on_port(pid, port).items() if inode in mine]
    if not stats:
        return None
    return sum(v[0] for v in stats), sum(v[1] for v in stats)


def listening(pid, port):
    """True when process pid has a UDP socket bound to port (LCM binds it on the first subscribe)."""
    return socket_stats(pid, port) is not None


# --- command lines -----------------------------------------------------------------------------------
def program(env_name, default):
    """The command line of a program: $env_name (a command line, arguments allowed) or [default]."""
    override = os.environ.get(env_name)
    return shlex.split(override) if override else [default]


def daemon_argv(which, scenario, sets=(), mode=None, url=None, prefix="", duration=None, transport=None):
    """hdrac-controller or hdrac-plant ($HDRAC_CONTROLLER_BIN / $HDRAC_PLANT_BIN) on a scenario: --config,
    one --set per override, --lockstep|--realtime, --lcm-url, --transport, --channel-prefix, and for the plant
    --duration (it ends the run itself)."""
    argv = program(f"HDRAC_{which.upper()}_BIN", build_program(f"hdrac-{which}")) + ["--config", scenario]
    for s in sets:
        argv += ["--set", s]
    if mode:
        argv.append(f"--{mode}")
    if url:
        argv += ["--lcm-url", url]
    if transport:
        argv += ["--transport", transport]
    if prefix:
        argv += ["--channel-prefix", prefix]
    if duration is not None:
        argv += ["--duration", repr(float(duration))]
    return argv


def logger_argv(kind, url, log, prefix="", channels=None, stats_json=None, quiet=True, realtime=False, transport=None):
    """The logger's command line: `hdrac` (build/bin/hdrac-logger, $HDRAC_LOGGER_BIN) or `lcm-logger` (the
    wheel's, $HDRAC_LCM_LOGGER_BIN), recording `channels` (an LCM regex; default the prefix's hdrac
    channels) from url (lcm-logger's with LOGGER_RECV_BUF; hdrac-logger has its own default) into log, overwriting it. `realtime`: the controller answers
    only the newest state, so hdrac-logger counts its state_seq gaps without warning of each. `transport`:
    hdrac-logger's --transport (lcm-logger is LCM's)."""
    channels = channels if channels is not None else hdrac_channels.pattern(prefix)
    if kind == "lcm-logger":
        return program("HDRAC_LCM_LOGGER_BIN", lcm_bin("lcm-logger")) + (["-q"] if quiet else []) + [
            "-f", f"--lcm-url={with_recv_buf(url)}", f"--channel={channels}", log]
    if kind != "hdrac":
        raise ToolError(f"unknown logger {kind!r} (one of {', '.join(LOGGERS)})")
    argv = program("HDRAC_LOGGER_BIN", build_program("hdrac-logger")) + [
        "--force", "--lcm-url", url, "--channels", channels, "--priority", str(LOGGER_PRIORITY)]
    if transport:
        argv += ["--transport", transport]
    if prefix:
        argv += ["--channel-prefix", prefix]
    if stats_json:
        argv += ["--stats-json", stats_json]
    if quiet:
        argv.append("-q")
    if realtime:
        argv.append("--quiet-answers")
    return argv + [log]


def print_config(argv):
    """The effective configuration a program reports with --print-config (argv without that flag), as a
    dict. Raises ToolError with the program's own one-line reason when it refuses the configuration."""
    try:
        r = subprocess.run(argv + ["--print-config"], capture_output=True, text=True, timeout=60,
                           stdin=subprocess.DEVNULL)
    except OSError as e:
        raise ToolError(f"cannot run {argv[0]}: {e.strerror}", code=1)
    if r.returncode != 0:
        lines = (r.stderr.strip() or r.stdout.strip() or f"exit status {r.returncode}").splitlines()
        raise ToolError(lines[-1], code=2 if r.returncode == 2 else 1)
    try:
        return json.loads(r.stdout)
    except ValueError:
        raise ToolError(f"{argv[0]} --print-config printed no JSON: {r.stdout[:200]!r}", code=1)


def logger_stats(path):
    """hdrac-logger's --stats-json, or None when it is missing or unreadable."""
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, ValueError):
        return None


# --- children ----------------------------------------------------------------------------------------
def describe_status(code):
    if code is None:
        return "running"
    if code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exited with status {code}"


def can_fifo(priority=LOGGER_PRIORITY):
    """True when this process may put a child at SCHED_FIFO (real root, not only root of a user namespace)."""
    try:
        return subprocess.run(["chrt", "-f", str(priority), "true"], capture_output=True).returncode == 0
    except OSError:
        return False


def _child_setup(priority):
    os.setsid()
    if priority:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
        except OSError:
            try:
                os.setpriority(os.PRIO_PROCESS, 0, LOGGER_NICE)
            except OSError:
                pass
    try:  # the child gets SIGTERM if the one who started it dies without stopping it
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


class Child:
    """One child process of a run. `priority`: the logger policy (SCHED_FIFO priority, else nice -10).
    `output`: a file for its stdout and stderr (None: inherited). `netns`: run it in that network namespace
    (ip netns exec). Reaped with wait4, so its peak RSS is known (max_rss_kb)."""

    def __init__(self, name, argv, priority=None, output=None, env=None, netns=None, ready=None, ready_what=None):
        self.name, self.argv, self.priority, self.output_path, self.env, self.netns = name, argv, priority, output, env, netns
        # ready(): true once its subscription is in place (see the module's docstring); None: LCM_SETTLE_S
        # after its socket is bound
        self.ready, self.ready_what = ready or settled(), ready_what or f"settled {LCM_SETTLE_S:g} s"
        self.proc = None
        self.stopping = False
        self.returncode = None
        self.max_rss_kb = 0
        self.pidfd = None
        self._out = None

    def start(self):
        argv = (["ip", "netns", "exec", self.netns] + self.argv) if self.netns else self.argv
        if self.output_path:
            self._out = open(self.output_path, "w")
        try:
            self.proc = subprocess.Popen(argv, preexec_fn=lambda: _child_setup(self.priority), stdin=subprocess.DEVNULL,
                                         stdout=self._out, stderr=subprocess.STDOUT if self._out else None, env=self.env)
        except OSError as e:
            raise ToolError(f"cannot start the {self.name} ({argv[0]}): {e.strerror}", code=1)
        try:
            self.pidfd = os.pidfd_open(self.proc.pid)
        except (AttributeError, OSError):
            self.pidfd = None
        return self

    @property
    def pid(self):
        return self.proc.pid

    def raised(self):
        """True when the child runs at the priority asked for (SCHED_FIFO or LOGGER_NICE), or asked none."""
        if not self.priority or self.poll() is not None:
            return True
        try:
            return (os.sched_getscheduler(self.pid) == os.SCHED_FIFO
                    or os.getpriority(os.PRIO_PROCESS, self.pid) == LOGGER_NICE)
        except OSError:
            return True

    def poll(self):
        """The exit code (negative: killed by that signal) once it has exited, else None."""
        if self.proc is None:
            return None
        if self.returncode is None:
            try:
                pid, status, ru = os.wait4(self.proc.pid, os.WNOHANG)
            except ChildProcessError:  # reaped elsewhere: its status is lost
                self.returncode = self.proc.returncode if self.proc.returncode is not None else 255
                return self.returncode
            if pid == 0:
                return None
            self.returncode = -os.WTERMSIG(status) if os.WIFSIGNALED(status) else os.WEXITSTATUS(status)
            self.max_rss_kb = ru.ru_maxrss
            self.proc.returncode = self.returncode  # reaped here: Popen must not wait for it again
            if self.pidfd is not None:
                os.close(self.pidfd)
                self.pidfd = None
            if self._out:
                self._out.close()
        return self.returncode

    def alive(self):
        return self.proc is not None and self.poll() is None

    def wait(self, timeout=None):
        """Waits for the exit; the exit code, or None on a timeout."""
        end = None if timeout is None else time.monotonic() + timeout
        while self.poll() is None:
            left = None if end is None else end - time.monotonic()
            if left is not None and left <= 0:
                return None
            if self.pidfd is not None:
                select.select([self.pidfd], [], [], left if left is not None else 1.0)
            else:
                time.sleep(0.005 if left is None else min(0.005, left))
        return self.returncode

    def send(self, sig):
        if self.alive():
            try:
                os.kill(self.pid, sig)
            except ProcessLookupError:
                pass

    def stop(self, sig=signal.SIGTERM, timeout=STOP_TIMEOUT_S):
        """Signals the child and waits; returns a failure message or None. A child that ended on its own is
        left alone (whoever watched it reported that)."""
        if self.proc is None or (self.poll() is not None and not self.stopping):
            return None
        self.stopping = True
        if self.poll() is None:
            self.send(sig)
            if self.wait(timeout) is None:
                self.send(signal.SIGKILL)
                self.wait()
                return f"the {self.name} did not stop within {timeout:g} s of {sig.name}; killed"
        if self.returncode not in (0, -sig):
            return f"the {self.name} {describe_status(self.returncode)} when stopped"
        return None

    def output(self):
        """What it printed, when it has an output file (bytes that are not UTF-8, such as a channel name off
        the wire, as U+FFFD)."""
        if not self.output_path:
            return ""
        try:
            with open(self.output_path, errors="replace") as f:
                return f.read()
        except OSError:
            return ""


def settled(seconds=LCM_SETTLE_S):
    """A ready() that holds `seconds` after its first call (made once the child's socket is bound)."""
    first = []

    def ready():
        if not first:
            first.append(time.monotonic())
        return time.monotonic() - first[0] >= seconds
    return ready


def logger_child(kind, url, log, prefix="", channels=None, stats_json=None, quiet=True, realtime=False,
                 name="logger", transport=None, **kw):
    """A logger Child under the logger priority policy. An existing log is removed (it would be overwritten):
    hdrac-logger creating it again is the sign that it has subscribed."""
    if kind == "hdrac":
        if os.path.lexists(log) and not os.path.isdir(log):
            os.unlink(log)
        kw.setdefault("ready", lambda: os.path.exists(log))
        kw.setdefault("ready_what", f"created {log}")
    return Child(name, logger_argv(kind, url, log, prefix, channels, stats_json, quiet, realtime, transport),
                 priority=LOGGER_PRIORITY, **kw)


def wait_listening(child, port, timeout, idle=None, last=False, stop=None):
    """None once the child is up: it listens on the LCM port and child.ready() holds (the last child of a
    run is not waited for beyond its socket). A failure message if it dies first (unless it is the last
    child: then whoever supervises the run reports its death) or the timeout passes. `idle(seconds)` is
    called while waiting (default: sleep); `stop()` true ends the wait early."""
    idle = idle or time.sleep
    end = time.monotonic() + timeout
    bound = port is None
    while time.monotonic() < end:
        if child.poll() is not None:
            return None if last else f"the {child.name} {describe_status(child.returncode)} while starting"
        if stop and stop():
            return None
        bound = bound or listening(child.pid, port)
        if bound and (last or child.ready()):
            return None
        idle(0.01)
    if not bound:
        return f"the {child.name} did not subscribe on LCM port {port} within {timeout:g} s"
    return f"the {child.name} listens on LCM port {port} but has not {child.ready_what} within {timeout:g} s"


def start_all(children, port, timeout=10.0, idle=None, stop=None, on_started=None):
    """Starts children in order, each once the one before listens. Returns a failure message or None;
    `on_started(child)` is called after each one listens."""
    for i, child in enumerate(children):
        if stop and stop():
            return None
        child.start()
        failure = wait_listening(child, port, timeout, idle, last=i == len(children) - 1, stop=stop)
        if failure:
            return failure
        if on_started:
            on_started(child)
    return None


def drain_logger(logger, port, idle=None):
    """Waits until the logger has read everything queued on its socket (three quiet looks LOGGER_DRAIN_S
    apart); returns the datagrams the kernel dropped on it."""
    idle = idle or time.sleep
    if port is None:
        idle(3 * LOGGER_DRAIN_S)
        return 0
    end = time.monotonic() + LOGGER_DRAIN_TIMEOUT_S
    quiet = 0
    stats = None
    while time.monotonic() < end and quiet < 3:
        idle(LOGGER_DRAIN_S)
        stats = socket_stats(logger.pid, port)
        quiet = quiet + 1 if stats is None or stats[0] == 0 else 0
    return stats[1] if stats else 0


def stop_all(daemons, loggers, port, idle=None):
    """Stops the daemons in the order given (the plant first: it is the clock), then each logger once its
    socket queue is empty (SIGINT). Returns failure messages."""
    failures = []
    for d in daemons:
        msg = d.stop(signal.SIGTERM)
        if msg:
            failures.append(msg)
    for logger in loggers:
        if logger.alive():
            drops = drain_logger(logger, port, idle)
            if drops:
                failures.append(f"the kernel dropped {drops} datagrams on the {logger.name}'s socket (the machine "
                                f"was too busy for it): the log is incomplete")
        msg = logger.stop(signal.SIGINT)
        if msg:
            failures.append(msg)
    return failures


def wait_any(children, fd=None, timeout=0.02):
    """Waits up to timeout for a child to exit or fd (an LCM file descriptor) to become readable; True
    when fd is readable."""
    fds = [c.pidfd for c in children if c.pidfd is not None and c.returncode is None]
    if fd is not None:
        fds.append(fd)
    if not fds:
        time.sleep(timeout)
        return False
    try:
        ready, _, _ = select.select(fds, [], [], timeout)
    except InterruptedError:
        return False
    return fd is not None and fd in ready
