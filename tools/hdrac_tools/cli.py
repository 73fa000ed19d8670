"""The hdrac command line: launch, target, path, metrics, plot, view, export, spy, replay, bench, sweep."""
import argparse
import json
import os
import sys

from .paths import ToolError, build_program

USAGE = """usage: hdrac COMMAND [ARGS...]

commands:
  launch SCENARIO.yaml [flags]   run plant, controller and a logger for one scenario (launch --help)
  target X Y Z [--step [--orientation W X Y Z]]   a jerk-limited move to a new goal (HDRAC_TRAJECTORY),
                                 or with --step the paper's step target (HDRAC_TARGET)
  path FILE.yaml                 send the controller a trajectory block (HDRAC_TRAJECTORY)
  metrics LOG                    the run's figures as one JSON object
  plot LOG... [-o DIR]           PNG figures of one log, or several overlaid
  view LOG [LOG2] [-o FILE.html] the arm in 3D: one self-contained page (a second log is a ghost arm)
  view --live [--lcm-url URL]    the same page on http://127.0.0.1:8765/, fed by a running launch
  export LOG -o FILE.mcap        the log as MCAP with JSON schemas, for Foxglove
  spy [lcm-spy args]             lcm-spy with the hdrac types on its classpath
  replay LOG [args]              build/bin/hdrac-replay: recompute every logged command, compare bit for bit
  bench [-o FILE] [args]         build/bin/hdrac-bench: the benchmarks, one JSON document
  sweep [--arms A,B] [--starts N] [--seed S]   the any-arm sweep with its oracle; a table per arm (sweep --help)

The build tree is <repo>/build, or $HDRAC_BUILD_DIR."""


def cmd_metrics(argv):
    from . import logread, metrics
    p = argparse.ArgumentParser(prog="hdrac metrics", description="The figures of one run as one JSON object.")
    p.add_argument("log", metavar="LOG")
    p.add_argument("--channel-prefix", metavar="P", default=None,
                   help="the channels' prefix (default: the one found in the log)")
    p.add_argument("--until", metavar="S|config|end", default="config",
                   help="end of the window: S seconds, the configured duration (default; the end of the log "
                        "when the log has no HDRAC_CONFIG with one), or the end of the log")
    p.add_argument("--touch-enter", type=float, default=metrics.TOUCH_ENTER_M, metavar="M",
                   help=f"|N| below this enters the boundary band, m (default {metrics.TOUCH_ENTER_M})")
    p.add_argument("--touch-exit", type=float, default=metrics.TOUCH_EXIT_M, metavar="M",
                   help=f"|N| above this leaves it, m (default {metrics.TOUCH_EXIT_M})")
    p.add_argument("--indent", type=int, default=2, metavar="N")
    a = p.parse_args(argv)
    until = {"config": "config", "end": None}.get(a.until)
    if until is None and a.until != "end":
        try:
            until = float(a.until)
        except ValueError:
            raise ToolError(f"--until {a.until!r}: expected seconds, config or end")
    if not 0 < a.touch_enter <= a.touch_exit:
        raise ToolError("need 0 < --touch-enter <= --touch-exit")
    log = logread.read_log(a.log, a.channel_prefix)
    out = metrics.compute(log, until=until, touch_enter=a.touch_enter, touch_exit=a.touch_exit)
    print(json.dumps(out, indent=a.indent if a.indent > 0 else None))
    return 0


def cmd_plot(argv):
    from . import logread, plots
    p = argparse.ArgumentParser(prog="hdrac plot",
                                description="PNG figures of one log, or of several overlaid; prints their paths.")
    p.add_argument("logs", nargs="+", metavar="LOG")
    p.add_argument("-o", "--output", metavar="DIR", help="default: <first log without extension>-plots/")
    p.add_argument("--channel-prefix", metavar="P", default=None)
    p.add_argument("--max-points", type=int, default=None, metavar="N",
                   help="thin every series, as the log is read, to its minimum and maximum over each of at most "
                        "2N buckets of samples (every extreme kept; a series of at most N samples is drawn "
                        "unchanged), so memory does not grow with the log (default: every sample)")
    a = p.parse_args(argv)
    if a.max_points is not None and a.max_points < 1:
        raise ToolError("--max-points must be at least 1")
    thin = plots.thinning(a.max_points) if a.max_points else None
    logs = [logread.read_log(path, a.channel_prefix, thin=thin) for path in a.logs]
    out_dir = a.output or os.path.splitext(a.logs[0])[0] + "-plots"
    for path in plots.write_plots(logs, out_dir):
        print(path)
    return 0


def exec_build_program(name, argv, what):
    prog = build_program(name)
    if not os.access(prog, os.X_OK):
        raise ToolError(f"{prog} is not built ({what}); run make build or set HDRAC_BUILD_DIR", code=127)
    sys.stdout.flush()
    os.execv(prog, [prog] + list(argv))


def main(argv=None):
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help", "help"):
        print(USAGE)
        return 0 if argv else 2
    cmd, rest = argv[0], argv[1:]
    try:
        if cmd == "launch":
            from . import launch
            return launch.main(rest)
        if cmd == "target":
            from . import target
            return target.main(rest)
        if cmd == "path":
            from . import path
            return path.main(rest)
        if cmd == "metrics":
            return cmd_metrics(rest)
        if cmd == "plot":
            return cmd_plot(rest)
        if cmd == "view":
            from . import view
            return view.main(rest)
        if cmd == "export":
            from . import export
            return export.main(rest)
        if cmd == "spy":
            from . import spy
            return spy.main(rest)
        if cmd == "sweep":
            from . import sweep
            return sweep.main(rest)
        if cmd == "replay":
            return exec_build_program("hdrac-replay", rest, "the replay tool")
        if cmd == "bench":
            return exec_build_program("hdrac-bench", rest, "the benchmarks")
        print(f"hdrac: unknown command {cmd!r}\n\n{USAGE}", file=sys.stderr)
        return 2
    except ToolError as e:
        print(f"hdrac {cmd}: {e}", file=sys.stderr)
        return e.code
    except KeyboardInterrupt:
        return 130
