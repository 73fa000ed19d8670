"""The hdrac command line: launch, target, path, metrics, plot, view, export, spy, replay, agree, bench, sweep."""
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
  agree LOG [--duration S]       the log's torques open loop on ODE, MuJoCo, Pinocchio and the model: state
                                 differences of each pair (agree --help)
  bench [-o FILE] [args]         build/bin/hdrac-bench: the benchmarks, one JSON document
  bench --only tools [-o FILE]   the log tools' time and peak memory on 1-, 4- and 10-minute logs
  bench --only instructions      the tick's instruction count (callgrind), hdrac against its KDL peer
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
    log, out = metrics.figures(a.log, a.channel_prefix, until, a.touch_enter, a.touch_exit)
    logread.report_unreadable(log, "metrics")
    print(json.dumps(out, indent=a.indent if a.indent > 0 else None))
    return 0


def cmd_plot(argv):
    from . import logread, plots
    p = argparse.ArgumentParser(prog="hdrac plot",
                                description="PNG figures of one log, or of several overlaid; prints their paths.")
    p.add_argument("logs", nargs="+", metavar="LOG")
    p.add_argument("-o", "--output", metavar="DIR", help="default: <first log without extension>-plots/")
    p.add_argument("--channel-prefix", metavar="P", default=None)
    p.add_argument("--max-points", type=int, default=plots.MAX_POINTS, metavar="N",
                   help="thin every series, as the log is read, to its minimum and maximum over each of at most "
                        "2N buckets of samples (every extreme kept; a series of at most N samples is drawn "
                        f"unchanged), so memory does not grow with the log (default {plots.MAX_POINTS}, over ten "
                        "times the figures' width in pixels)")
    a = p.parse_args(argv)
    if a.max_points is not None and a.max_points < 1:
        raise ToolError("--max-points must be at least 1")
    thin = plots.thinning(a.max_points) if a.max_points else None
    logs = [logread.read_log(path, a.channel_prefix, thin=thin) for path in a.logs]
    for log in logs:
        logread.report_unreadable(log, "plot")
    out_dir = a.output or os.path.splitext(a.logs[0])[0] + "-plots"
    for path in plots.write_plots(logs, out_dir):
        print(path)
    return 0


def cmd_view(argv):
    # above both the page (view.py) and the live server (viewlive.py), which import neither the other
    from . import view, viewlive
    p = argparse.ArgumentParser(
        prog="hdrac view",
        description="The arm in 3D. With logs: one self-contained HTML page that opens offline (play, pause, "
                    "scrub, speed; FILE.html#t=S opens paused at S seconds); a second log is drawn as a ghost "
                    "arm beside the first (a third beside that). With --live: the same page on http://127.0.0.1:PORT/, fed the "
                    "HDRAC_STATE, HDRAC_STATUS and HDRAC_TARGET of a running launch.")
    p.add_argument("logs", nargs="*", metavar="LOG", help="one log or more: the first is the arm, the others "
                   "ghost arms beside it")
    p.add_argument("-o", "--output", metavar="FILE.html",
                   help="the page (default: <first log without extension>.html)")
    p.add_argument("--channel-prefix", metavar="P", default=None,
                   help="the channels' prefix (default: the one found in the log; live: none)")
    p.add_argument("--max-frames", type=int, default=view.MAX_FRAMES, metavar="N",
                   help=f"at most N frames per log in the page (default {view.MAX_FRAMES}); a longer log shows "
                        f"every k-th state")
    p.add_argument("--stream", action="store_true",
                   help="read each log in memory that does not grow with it: the frames are the last state of "
                        "each of at most --max-frames equal spans of time (instead of every k-th state)")
    p.add_argument("--live", action="store_true", help="serve the live view instead of writing a page")
    p.add_argument("--lcm-url", metavar="URL", default=None, help="live: LCM URL (default: LCM's default)")
    p.add_argument("--port", type=int, default=8765, metavar="PORT",
                   help="live: the port on 127.0.0.1 (default 8765; 0 picks a free one)")
    p.add_argument("--robot", metavar="URDF", default=None,
                   help="live: draw this robot from the start instead of waiting for the run's HDRAC_CONFIG")
    p.add_argument("--max-rate", type=float, default=60.0, metavar="HZ",
                   help="live: at most this many frames per second to the page (default 60); states in "
                        "between are skipped")
    a = p.parse_args(argv)
    if a.live:
        if a.logs or a.output:
            raise ToolError("--live takes no LOG and no -o")
        return viewlive.serve(lcm_url=a.lcm_url, prefix=a.channel_prefix or "", port=a.port,
                              robot=a.robot, max_rate=a.max_rate)
    if not a.logs:
        raise ToolError("give a LOG (or two), or --live")
    out = a.output or os.path.splitext(a.logs[0])[0] + ".html"
    if a.max_frames < 2:
        raise ToolError("--max-frames must be at least 2")
    print(view.write_page(a.logs, out, a.channel_prefix, a.max_frames, stream=a.stream))
    return 0


# The bench's sections written in Python (bench/NAME.py), each run on its own: tools (the log tools' time and
# peak memory on 1-, 4- and 10-minute logs), instructions (the tick's instruction count under callgrind).
PYTHON_BENCH_SECTIONS = ("tools", "instructions")


def bench_python_section(name, argv):
    import importlib.util
    from .paths import REPO_ROOT
    spec = importlib.util.spec_from_file_location(f"hdrac_bench_{name}", os.path.join(REPO_ROOT, "bench", name + ".py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.main(argv)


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
            return cmd_view(rest)
        if cmd == "export":
            from . import export
            return export.main(rest)
        if cmd == "spy":
            from . import spy
            return spy.main(rest)
        if cmd == "sweep":
            from . import sweep
            return sweep.main(rest)
        if cmd == "agree":
            from . import agree
            return agree.main(rest)
        if cmd == "replay":
            return exec_build_program("hdrac-replay", rest, "the replay tool")
        if cmd == "bench":
            only = [rest[i + 1] for i, x in enumerate(rest[:-1]) if x == "--only"]
            python = [x for x in only[-1].split(",") if x in PYTHON_BENCH_SECTIONS] if only else []
            if python:
                if only[-1] != python[0]:
                    raise ToolError(f"--only {python[0]} runs on its own (a section in Python): give the other "
                                    "sections in another run")
                return bench_python_section(python[0], [x for i, x in enumerate(rest) if x != "--only" and
                                                        not (i and rest[i - 1] == "--only")])
            return exec_build_program("hdrac-bench", rest, "the benchmarks")
        print(f"hdrac: unknown command {cmd!r}\n\n{USAGE}", file=sys.stderr)
        return 2
    except ToolError as e:
        print(f"hdrac {cmd}: {e}", file=sys.stderr)
        return e.code
    except KeyboardInterrupt:
        return 130
