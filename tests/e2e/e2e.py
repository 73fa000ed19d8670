"""Shared pieces of the end-to-end tests: the repository's programs, a private LCM URL, launching a
scenario, reading a log's metrics, checks (tests/support/rtevidence.py). Each test runs inside
tests/netns-run with its own port (HDRAC_LCM_URL); the real-time ones under tests/rt-evidence."""
import json
import os
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BUILD = os.environ.get("HDRAC_BUILD_DIR", os.path.join(ROOT, "build"))
sys.path.insert(0, os.path.join(ROOT, "tools"))
sys.path.insert(0, os.path.join(BUILD, "lcmtypes"))
sys.path.insert(0, os.path.join(ROOT, "tests", "support"))

from hdrac_tools import logread, metrics  # noqa: E402
import rtevidence  # noqa: E402,F401
from rtevidence import bound, mono_of_wall_us  # noqa: E402,F401  (for the tests: a check's bound and window)

URL = os.environ.get("HDRAC_LCM_URL", "udpm://239.255.76.67:7667?ttl=0")
HDRAC = os.path.join(ROOT, "tools", "hdrac")
BIN = os.path.join(BUILD, "bin")
_checks = rtevidence.CheckLog()


def check(cond, what, bound=None):
    """Prints ok/FAIL what. A check that holds a wall-clock measurement to a bound passes
    bound=bound(bound_ms, value_ms, (t0, t1)) (CLOCK_MONOTONIC s): tests/rt-evidence holds it to the bound plus
    the machine's own stalls in the window; any other failed check fails the test."""
    return _checks.check(cond, what, bound)


def delivered(done, expected, period_ms, window, what):
    """rtevidence.CheckLog.delivered: convergence is judged only on a run that delivered its periods."""
    return _checks.delivered(done, expected, period_ms, window, what)


def finish():
    status = _checks.finish_status()
    n = len(_checks.failures)
    print(f"{n} failed" if n else "all checks passed" if status == 0 else "no check ran")
    sys.exit(status)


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
    first = r.stdout.strip().splitlines()[0] if r.stdout.strip() else ""  # (then a line on the first mismatch)
    out = json.loads(first) if first.startswith("{") else {}
    return r.returncode, out, r.stdout + r.stderr


def payloads(log, channels=None):
    """{channel: [payload bytes, ...]} in log order."""
    import lcm
    out = {}
    for ev in lcm.EventLog(log, "r"):
        if channels is None or ev.channel in channels:
            out.setdefault(ev.channel, []).append(bytes(ev.data))
    return out


def deterministic(log):
    """{(channel,): [payload, ...]} of every channel but HDRAC_TIMING (wall-clock figures), HDRAC_CONFIG as
    (channel, source): its two publishers' order at the same simulated instant is a race. Two lockstep runs
    of a scenario give the same, count for count and byte for byte."""
    from hdrac import config_t
    from hdrac_tools import channels as CH
    out = {}
    for ch, msgs in payloads(log).items():
        if ch == CH.TIMING:
            continue
        for data in msgs:
            key = (ch, config_t.decode(data).source) if ch == CH.CONFIG else (ch,)
            out.setdefault(key, []).append(data)
    return out
