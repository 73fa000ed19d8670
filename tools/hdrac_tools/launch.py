"""tools/hdrac launch: the plant, the controller and a logger for one scenario run (harness.py starts and
stops them).

The plant ends the run itself: `--duration` is the scenario's (after the overrides), which the launcher
reads from `hdrac-plant --print-config`. In lockstep the plant publishes the states up to utime = duration
and exits once the last one is answered; in real time it exits `duration` wall seconds after its first
state. The launcher then stops the controller and, once its last messages are in, the logger. It watches
HDRAC_STATE itself, to fail a run whose simulation time stops advancing, and counts every hdrac message it
receives, to check the log against.
"""
import argparse
import os
import re
import signal
import sys
import tempfile
import time

from . import busrecv, channels, harness, schema
from .harness import DEFAULT_LCM_URL, describe_status
from .paths import ToolError, import_types

POLL_S = 0.02
# A real-time plant that has not ended the run this long after the duration is stuck or not honouring it.
OVERTIME_S = 5.0

ACTUATORS = {
    "ideal": ("plant.enforce_torque_limits=false", "plant.enforce_position_limits=false", "controller.limits=ignore",
              "controller.position_limits=false"),
    "real": ("plant.enforce_torque_limits=true", "plant.torque_limit_action=clip", "plant.enforce_position_limits=true",
             "controller.limits=scale", "controller.position_limits=true"),
}


def parser():
    p = argparse.ArgumentParser(
        prog="hdrac launch",
        description="Run one scenario: hdrac-plant, hdrac-controller and a logger over LCM, for the "
                    "scenario's duration (the plant ends the run); flags override the scenario file.")
    p.add_argument("scenario", metavar="SCENARIO.yaml")
    p.add_argument("--scheme", choices=schema.names("controller.scheme"))
    p.add_argument("--variant", choices=schema.names("controller.variant"))
    p.add_argument("--task", choices=schema.names("controller.task"))
    p.add_argument("--damping", choices=schema.names("controller.damping"))
    p.add_argument("--actuators", choices=ACTUATORS,
                   help="ideal: the paper's ideal actuators (the plant applies any torque, the controller runs "
                        "the paper's law: plant.enforce_torque_limits=false, plant.enforce_position_limits=false, "
                        "controller.limits=ignore, controller.position_limits=false); real: the plant clips every "
                        "torque at the URDF's effort and stops every joint at its lower/upper limit (both "
                        "counted), and the controller runs the limit-aware law with the position bound "
                        "(plant.enforce_torque_limits=true, plant.torque_limit_action=clip, "
                        "plant.enforce_position_limits=true, controller.limits=scale, "
                        "controller.position_limits=true). Default: as the scenario says. --set comes after it, so "
                        "'--actuators real --set controller.limits=ignore' is the paper's law on clipping drives")
    p.add_argument("--rate", type=float, metavar="HZ", help="control rate; sets controller.period = 1/HZ")
    p.add_argument("--engine", choices=schema.names("plant.engine"), help="the plant's physics engine (plant.engine)")
    p.add_argument("--duration", type=float, metavar="S",
                   help="simulated seconds (lockstep) or wall seconds (real time)")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--lockstep", dest="realtime", action="store_false", help="(default)")
    mode.add_argument("--realtime", dest="realtime", action="store_true")
    p.set_defaults(realtime=False)
    p.add_argument("--lockstep-rate", type=float, default=600.0, metavar="HZ",
                   help="lockstep: at most HZ periods per wall second (plant.lockstep_max_rate; default 600, "
                        "0: as fast as the pair goes, which takes both cores of a 2-core machine; unpaced, "
                        "lcm-logger lost messages in about half the runs). The states do not depend on it")
    p.add_argument("--log", metavar="FILE",
                   help="default out/<name>-<scheme>[-<variant>][-<task>][-<damping>][-realtime].lcmlog")
    p.add_argument("--logger", choices=harness.LOGGERS + ("none",), default="hdrac",
                   help="hdrac (default): build/bin/hdrac-logger, which counts what it drops; lcm-logger: "
                        "LCM's own (its queue of 30 messages per subscription overflows silently when it is "
                        "kept off the CPU); none: no log (measurements of the daemons alone)")
    p.add_argument("--lcm-url", metavar="URL",
                   help=f"default $LCM_DEFAULT_URL, else {DEFAULT_LCM_URL}")
    p.add_argument("--transport", choices=("udpm", "lcm", "memory"),
                   help="the daemons' and hdrac-logger's --transport: udpm (their default, hdrac's own sockets) "
                        "or lcm (stock LCM); memory joins buses within one process, so separate daemons refuse it")
    p.add_argument("--channel-prefix", metavar="P", default="")
    p.add_argument("--grace", type=float, default=1.0, metavar="S",
                   help="when a child dies, the others run on this long before they are stopped (default 1)")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                   help="any scenario key, passed to both daemons (repeatable; after the flags above)")
    p.add_argument("--summary-json", metavar="FILE",
                   help="write the run's outcome: each child's command line, pid, exit status and peak RSS, "
                        "the states seen, the logger's counts")
    p.add_argument("--startup-timeout", type=float, default=10.0, metavar="S",
                   help="longest wait for a child to listen and for the first HDRAC_STATE (default 10)")
    p.add_argument("--stall-timeout", type=float, default=10.0, metavar="S",
                   help="fail when no new HDRAC_STATE comes this long (lockstep: simulation time stuck; "
                        "default 10)")
    p.add_argument("-q", "--quiet", action="store_true")
    return p


# --- configuration ---------------------------------------------------------------------------------------
def overrides(args):
    sets = list(ACTUATORS[args.actuators]) if args.actuators else []
    for key, value in (("controller.scheme", args.scheme), ("controller.variant", args.variant),
                       ("controller.task", args.task), ("controller.damping", args.damping),
                       ("plant.engine", args.engine)):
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


def default_log(eff, args):
    parts = [str(eff["name"]), str(eff["controller"]["scheme"])]
    for flag in ("variant", "task", "damping"):
        if getattr(args, flag) is not None:
            parts.append(getattr(args, flag))
    if args.actuators == "real":
        parts.append("real")
    if args.realtime:
        parts.append("realtime")
    return os.path.join("out", "-".join(parts) + ".lcmlog")


def need_route(url):
    if harness.lcm_port(url) is not None and not harness.has_multicast_route():
        raise ToolError(f"no multicast route: LCM cannot use {url} here. Run inside a private network "
                        f"namespace (tests/netns-run tools/hdrac launch ...), or as root add one: "
                        f"ip route add 224.0.0.0/4 dev lo", code=1)


def open_lcm(url):
    """LCM, for sending."""
    import lcm
    need_route(url)
    try:
        return lcm.LCM(url)
    except RuntimeError as e:
        msg = " ".join(str(e).split())
        hint = " (no multicast route? see tests/netns-run)" if "multicast" in msg or "unreachable" in msg else ""
        raise ToolError(f"cannot create LCM on {url}{hint}: {msg[:200]}", code=1)


def open_bus(url, prefix):
    """The receiver of every hdrac channel under prefix (busrecv: LCM's own Python receive crashes on
    garbage datagrams)."""
    need_route(url)
    try:
        return busrecv.BusReceiver(url, accept=re.compile(channels.pattern(prefix)), rcvbuf=harness.LOGGER_RECV_BUF)
    except (OSError, ValueError) as e:
        raise ToolError(f"cannot listen on {url}: {e}", code=1)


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
        self.bus = None
        self.seen = {}  # channel -> genuine messages the launcher received since the logger listens
        self.fingerprints = {}  # channel -> the 8-byte fingerprint its messages start with
        self.counting = False
        self.config_sources = set()  # of the HDRAC_CONFIG heard: the controller's is its sign of life
        self.decoder = busrecv.Decoder()  # counts the states and configurations heard that do not decode

    def on_signal(self, signum, _frame):
        self.signalled = signum

    def genuine(self, channel, data):
        """Whether a message carries its channel's type (its fingerprint): the one kind both receivers hold
        to the same account. What else a blast puts on the group, fragmented garbage above all, two receivers
        reassemble differently as soon as one of them misses a datagram of it, so it is no witness."""
        fp = self.fingerprints.get(channel)
        return fp is not None and data[:8] == fp

    def on_message(self, channel, data):
        if self.counting and self.genuine(channel, data):
            self.seen[channel] = self.seen.get(channel, 0) + 1
        if channel == self.state_channel:
            self.on_state(data)
        elif channel == self.config_channel:
            config = self.decoder.decode(self.config_type, channel, data)
            if config is not None:
                self.config_sources.add(config.source)

    def on_state(self, data):
        msg = self.decoder.decode(self.state_type, self.state_channel, data)
        if msg is None:  # not a joint_state_t (a foreign or hostile packet): not the plant's clock
            return
        self.states += 1
        now = time.monotonic()
        if self.last_utime is None or msg.utime != self.last_utime:
            self.last_state_wall = now
        if self.first_state_wall is None:
            self.first_state_wall = now
        self.last_utime = msg.utime

    def handle_pending(self):
        # a bounded batch: under a flood the loop still gets back to its clock and its children
        self.bus.receive(self.on_message, limit=4096)

    def idle(self, seconds, children=()):
        """Handles LCM traffic for `seconds`, returning early when one of `children` exits."""
        end = time.monotonic() + seconds
        while True:
            left = end - time.monotonic()
            if left <= 0:
                return
            if harness.wait_any(children, self.bus.fileno(), min(left, POLL_S)):
                self.handle_pending()
            if any(c.poll() is not None for c in children):
                return

    def run(self):
        args = self.args
        url = args.lcm_url or os.environ.get("LCM_DEFAULT_URL") or DEFAULT_LCM_URL
        sets = overrides(args)
        if args.grace < 0:
            raise ToolError("--grace must not be negative")
        if not os.path.isfile(args.scenario):
            raise ToolError(f"{args.scenario}: {os.strerror(2) if not os.path.exists(args.scenario) else 'not a file'}")
        mode = "realtime" if args.realtime else "lockstep"
        base = {which: harness.daemon_argv(which, args.scenario, sets) for which in ("controller", "plant")}
        for what, argv in base.items():
            if os.path.sep in argv[0] and not os.access(argv[0], os.X_OK):
                raise ToolError(f"the {what} {argv[0]} is not built (make build)", code=1)
        eff = harness.print_config(base["plant"])
        duration = float(eff["duration"])
        if not duration > 0:
            raise ToolError(f"{args.scenario}: duration must be positive")
        log_path = args.log or default_log(eff, args)
        if os.path.dirname(log_path):
            os.makedirs(os.path.dirname(log_path), exist_ok=True)
        controller_argv = harness.daemon_argv("controller", args.scenario, sets, mode, url, args.channel_prefix,
                                              transport=args.transport)
        plant_argv = harness.daemon_argv("plant", args.scenario, sets, mode, url, args.channel_prefix, duration,
                                         transport=args.transport)

        types = import_types()
        self.state_type, self.config_type = types.joint_state_t, types.config_t
        self.fingerprints = {args.channel_prefix + ch: getattr(types, t)._get_packed_fingerprint()
                             for ch, t in channels.TYPES.items()}
        self.bus = open_bus(url, args.channel_prefix)
        self.state_channel = args.channel_prefix + channels.STATE
        self.config_channel = args.channel_prefix + channels.CONFIG
        # The launcher counts every message, to check the log against.
        port = self.port = harness.lcm_port(url)
        stats_path = None
        children = []
        if args.logger != "none":
            if args.logger == "hdrac":
                fd, stats_path = tempfile.mkstemp(prefix="hdrac-logger-", suffix=".json")
                os.close(fd)
            children.append(harness.logger_child(args.logger, url, log_path, args.channel_prefix,
                                                 stats_json=stats_path, quiet=args.quiet, realtime=args.realtime,
                                                 transport=args.transport))
        children += [harness.Child("controller", controller_argv, ready=lambda: "controller" in self.config_sources,
                                   ready_what="published its HDRAC_CONFIG"),
                     harness.Child("plant", plant_argv)]
        daemons = children[-2:]

        self.say(f"{eff['name']} ({eff['controller']['scheme']}, {'real time' if args.realtime else 'lockstep'}, "
                 f"{duration:g} s) -> {log_path if args.logger != 'none' else 'no log'}")
        old = {s: signal.signal(s, self.on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
        failure = None
        wall0 = time.monotonic()

        def started(child):
            if child.priority and not child.raised():
                self.say(f"note: not permitted to raise the {child.name}'s priority; on a busy machine it may "
                         f"fall behind (the launcher checks the log)")
            if child is children[0] and args.logger != "none":
                self.counting = True

        try:
            failure = harness.start_all(children, port, args.startup_timeout, idle=self.idle,
                                        stop=lambda: self.signalled, on_started=started)
            if not failure and not self.signalled:
                failure = self.supervise(children, daemons[1], duration, wall0)
        finally:
            stop_failures = harness.stop_all([daemons[1], daemons[0]], children[:-2], port, idle=self.idle)
            for s, h in old.items():
                signal.signal(s, h)
            self.bus.close()
        stats = harness.logger_stats(stats_path) if stats_path else None
        if stats_path:
            os.unlink(stats_path)
        if not failure and not stop_failures and args.logger != "none" and os.path.exists(log_path):
            lost = self.missing_from_log(log_path) or (self.logger_dropped(stats) if stats_path else None)
            if lost:
                stop_failures.append(lost)
        failure = failure or (stop_failures[0] if stop_failures else None)
        for extra in stop_failures[1:]:
            self.say(extra)
        wall = time.monotonic() - wall0
        heard = self.decoder.summary()
        if heard:
            self.say(f"note: the launcher heard {heard} on the bus")
        if args.summary_json:
            self.write_summary(args.summary_json, children, log_path, wall, failure, stats)
        where = f"log {log_path}" if args.logger != "none" else "no log"
        if self.signalled and not failure:
            self.say(f"stopped by {signal.Signals(self.signalled).name} after {wall:.1f} s wall; {where}")
            return 0
        if failure:
            print(f"hdrac launch: failed: {failure}; {where}", file=sys.stderr, flush=True)
            return 1
        sim = (self.last_utime or 0) * 1e-6
        what = f"{sim:.3f} s simulated" if not args.realtime else f"{duration:g} s"
        self.say(f"done: {what} in {wall:.1f} s wall, {self.states} states; {where}")
        return 0

    def supervise(self, children, plant, duration, wall0):
        """Until the plant ends the run (exit 0), a child dies (then the grace period), or a signal."""
        args = self.args
        died = None
        died_at = None
        while True:
            self.idle(POLL_S, children)
            now = time.monotonic()
            if self.signalled:
                return None
            for child in children:
                code = child.poll()
                if code is not None and not child.stopping and died is None:
                    if child is plant and code == 0:
                        return None  # the run is complete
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
            if now - self.last_state_wall > args.stall_timeout:
                return (f"simulation time stuck at {self.last_utime * 1e-6:.3f} s for {args.stall_timeout:g} s "
                        f"(no new HDRAC_STATE)")
            if args.realtime and now - self.first_state_wall > duration + OVERTIME_S:
                return f"the plant did not end the run {OVERTIME_S:g} s after its duration of {duration:g} s"
            if not args.realtime and self.last_utime > (duration + 1.0) * 1e6:
                return f"the plant ran past the duration of {duration:g} s (simulation time {self.last_utime * 1e-6:.3f} s)"

    def missing_from_log(self, log_path):
        """A failure message when the log holds fewer genuine messages on a channel than the launcher
        received."""
        import lcm
        logged = {}
        ev_log = lcm.EventLog(log_path, "r")
        try:
            ev = ev_log.read_next_event()
            while ev is not None:
                if self.genuine(ev.channel, ev.data):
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
        who = "hdrac-logger" if self.args.logger == "hdrac" else self.args.logger
        return (f"the log lacks {sum(short.values())} of the {sum(self.seen.values())} genuine messages the launcher "
                f"received ({detail}): {who} lost them")

    @staticmethod
    def logger_dropped(stats):
        """A failure message when hdrac-logger says it dropped messages (or wrote no summary)."""
        if stats is None:
            return "hdrac-logger wrote no summary (--stats-json)"
        d = stats["dropped"]
        if not d["total"]:
            return None
        return (f"hdrac-logger dropped {d['total']} messages (ring full {d['ring_full']}, oversize {d['oversize']}, "
                f"write failed {d['write_failed']}, socket {d['socket']}): the log is incomplete")

    def write_summary(self, path, children, log_path, wall, failure, stats):
        import json
        out = {"log": log_path if self.args.logger != "none" else None, "logger": self.args.logger,
               "wall_s": wall, "states_seen": self.states, "failure": failure,
               "children": {c.name: {"argv": c.argv, "pid": c.proc.pid if c.proc else None,
                                     "exit": c.returncode, "max_rss_kb": c.max_rss_kb} for c in children},
               "logger_stats": stats, "bus": self.bus.counters.as_dict() if self.bus else None,
               "undecodable": dict(sorted(self.decoder.undecodable.items()))}
        with open(path, "w") as f:
            json.dump(out, f, indent=1)


def main(argv):
    args = parser().parse_args(argv)
    if args.transport == "memory":
        raise ToolError("--transport memory joins buses within one process (tests of whole nodes); the launcher "
                        "starts the daemons as separate processes: use udpm or lcm")
    return Launch(args).run()
