"""Shared pieces of the end-to-end tests: the repository's programs, a private LCM URL, launching a
scenario, reading a log's metrics. Each test runs inside tests/netns-run with its own port (HDRAC_LCM_URL)."""
import json
import os
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BUILD = os.environ.get("HDRAC_BUILD_DIR", os.path.join(ROOT, "build"))
sys.path.insert(0, os.path.join(ROOT, "tools"))
sys.path.insert(0, os.path.join(BUILD, "lcmtypes"))

from hdrac_tools import logread, metrics  # noqa: E402

URL = os.environ.get("HDRAC_LCM_URL", "udpm://239.255.76.67:7667?ttl=0")
HDRAC = os.path.join(ROOT, "tools", "hdrac")
BIN = os.path.join(BUILD, "bin")
failures = []


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what, flush=True)
    if not cond:
        failures.append(what)


def finish():
    print(f"{len(failures)} failed" if failures else "all checks passed")
    sys.exit(1 if failures else 0)


def workdir(name):
    d = os.path.join(BUILD, "test-output", name)
    os.makedirs(d, exist_ok=True)
    return d


def launch(scenario, log, *flags, timeout=300):
    """tools/hdrac launch (hdrac-logger, which loses nothing silently); its exit code."""
    cmd = [HDRAC, "launch", os.path.join(ROOT, "scenarios", scenario), "--log", log, "--lcm-url", URL, "-q", *flags]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    if r.returncode != 0:
        print(r.stdout, r.stderr, sep="\n")
    return r.returncode


def log_metrics(log):
    return metrics.compute(logread.read_log(log, None))


def replay(log):
    r = subprocess.run([os.path.join(BIN, "hdrac-replay"), log, "--json"], capture_output=True, text=True, timeout=300)
    out = json.loads(r.stdout) if r.stdout.strip().startswith("{") else {}
    return r.returncode, out, r.stdout + r.stderr


def payloads(log, channels=None):
    """{channel: [payload bytes, ...]} in log order."""
    import lcm
    out = {}
    for ev in lcm.EventLog(log, "r"):
        if channels is None or ev.channel in channels:
            out.setdefault(ev.channel, []).append(bytes(ev.data))
    return out
