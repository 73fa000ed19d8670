"""The bench's tools section: the wall time and peak RSS of the log tools (metrics with the configured window
and with the whole log as its window, plot, view, export) on 1 kHz logs of 1, 4 and 10 minutes, and how they
grow. Run by `tools/hdrac bench --only tools [-o FILE]`.

The logs are one lockstep run of scenarios/circle-beyond-reach.yaml at 1 kHz for 60 s (a trajectory, so
every figure and the desired path are drawn), repeated back to back (tests/tools/longlog.py) to each length;
--source LOG uses a given log instead of the run. Each tool runs once per log, one at a time, as a child
whose peak RSS is its own (wait4's ru_maxrss). The figures are not timing-sensitive like the real-time
sections, but a shared machine moves them: the report says what else was running only if you note it. Each run
also gives its CPU time (user + system, wait4's rusage) and the load average when it ended: on a machine
shared with other jobs the wall time is the CPU time stretched by the load, the CPU time is the tool's own.
"""
import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
HDRAC = os.path.join(REPO, "tools", "hdrac")
SCENARIO = os.path.join(REPO, "scenarios", "circle-beyond-reach.yaml")
TOOLS = {  # name -> arguments after the log (OUT: a path in the work directory)
    "metrics": ["metrics", "{log}"],
    "metrics-end": ["metrics", "{log}", "--until", "end"],   # the window the whole log
    "plot": ["plot", "{log}", "--max-points", "2000", "-o", "{out}"],
    "view": ["view", "{log}", "--stream", "-o", "{out}.html"],
    "export": ["export", "{log}", "-o", "{out}.mcap"],
}
MINUTES = (1, 4, 10)


def timed(argv):
    """(wall s, CPU s (user + system), peak RSS MiB, exit code) of one child."""
    t0 = time.monotonic()
    with open(os.devnull, "wb") as null:
        p = subprocess.Popen(argv, stdout=null, stderr=subprocess.PIPE)
        _, status, usage = os.wait4(p.pid, 0)
        err = p.stderr.read().decode(errors="replace")
        p.stderr.close()
        p.returncode = os.waitstatus_to_exitcode(status)
    wall = time.monotonic() - t0
    if p.returncode != 0:
        sys.stderr.write(err)
    return wall, usage.ru_utime + usage.ru_stime, usage.ru_maxrss / 1024.0, p.returncode


def source_seconds(path):
    sys.path.insert(0, os.path.join(REPO, "tools"))
    from hdrac_tools import logread
    log = logread.read_log(path, thin=logread.Thinning(1, sample=True))
    return float(log.last_rows["state"]["utime"] - log.first_rows["state"]["utime"]) / 1e6


def main(argv=None):
    p = argparse.ArgumentParser(prog="hdrac bench --only tools", description=__doc__.split("\n\n")[0])
    p.add_argument("-o", "--output", metavar="FILE", help="the JSON document (default: stdout)")
    p.add_argument("--source", metavar="LOG", help="repeat this log instead of a 60 s lockstep run")
    p.add_argument("--minutes", default=",".join(map(str, MINUTES)), metavar="A,B,C")
    p.add_argument("--tools", default=",".join(TOOLS), metavar="T,...", help="of " + ", ".join(TOOLS))
    p.add_argument("--keep", metavar="DIR", help="keep the logs and outputs in DIR")
    p.add_argument("--lcm-url", metavar="URL", default="udpm://239.255.76.68:7668?ttl=0",
                   help="the lockstep run's LCM URL")
    a = p.parse_args(argv)
    minutes = [float(m) for m in a.minutes.split(",") if m]
    tools = [t for t in a.tools.split(",") if t]
    bad = [t for t in tools if t not in TOOLS]
    if bad or not minutes or any(m <= 0 for m in minutes):
        p.error(f"unknown tool {bad[0]}" if bad else "--minutes: positive numbers")
    work = a.keep or tempfile.mkdtemp(prefix="hdrac-bench-tools-")
    os.makedirs(work, exist_ok=True)
    t_start = time.monotonic()
    try:
        src = a.source
        if src is None:
            src = os.path.join(work, "source.lcmlog")
            r = subprocess.run([HDRAC, "launch", SCENARIO, "--rate", "1000", "--duration", "60", "--lockstep",
                                "--log", src, "--lcm-url", a.lcm_url, "-q"], capture_output=True, text=True)
            if r.returncode != 0:
                sys.exit(f"bench tools: the lockstep run failed: {r.stderr.strip()}")
        sys.path.insert(0, os.path.join(REPO, "tests", "tools"))
        import longlog
        seconds = source_seconds(src)
        out = {"source": os.path.basename(src), "source_seconds": round(seconds, 3), "logs": [], "tools": {}}
        logs = []
        for m in minutes:
            repeat = max(1, int(round(m * 60 / seconds)))
            path = os.path.join(work, f"tools-{m:g}min.lcmlog")
            longlog.write(src, path, repeat)
            logs.append(path)
            out["logs"].append({"minutes": m, "repeats": repeat, "bytes": os.path.getsize(path)})
        for tool in tools:
            runs = []
            for m, path in zip(minutes, logs):
                dest = os.path.join(work, f"{tool}-{m:g}min")
                argv = [HDRAC] + [x.format(log=path, out=dest) for x in TOOLS[tool]]
                wall, cpu, rss, code = timed(argv)
                runs.append({"minutes": m, "wall_s": round(wall, 2), "cpu_s": round(cpu, 2),
                             "peak_rss_mib": round(rss, 1), "exit": code, "loadavg": round(os.getloadavg()[0], 1)})
                print(f"tools: {tool} {m:g} min: {wall:.1f} s wall, {cpu:.1f} s CPU, {rss:.0f} MiB"
                      + (f", exit {code}" if code else ""), file=sys.stderr)
            first, last = runs[0], runs[-1]
            span = last["minutes"] / first["minutes"]
            out["tools"][tool] = {
                "argv": TOOLS[tool], "runs": runs,
                "time_ratio": round(last["wall_s"] / first["wall_s"], 2) if first["wall_s"] else None,
                "cpu_ratio": round(last["cpu_s"] / first["cpu_s"], 2) if first["cpu_s"] else None,
                "rss_ratio": round(last["peak_rss_mib"] / first["peak_rss_mib"], 2),
                "length_ratio": span,
                "slope_s_per_min": round(float(np.polyfit([r["minutes"] for r in runs],
                                                          [r["wall_s"] for r in runs], 1)[0]), 2)
                if len(runs) > 1 else None,
            }
        out["wall_seconds"] = round(time.monotonic() - t_start, 1)
        out["loadavg_at_end"] = os.getloadavg()[0]
        doc = json.dumps({"tools": out}, indent=2)
        if a.output:
            os.makedirs(os.path.dirname(os.path.abspath(a.output)), exist_ok=True)
            with open(a.output, "w") as f:
                f.write(doc + "\n")
        else:
            print(doc)
        return 0 if all(r["exit"] == 0 for t in out["tools"].values() for r in t["runs"]) else 1
    finally:
        if not a.keep:
            shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
