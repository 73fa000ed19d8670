"""Timing bounds relative to what the machine delivered (tests/rt-evidence, docs/testing.md).

A real-time test judges its daemons by wall-clock bounds on a kernel without PREEMPT_RT, on a machine that
other work shares. A bound B on a value V measured over a window W holds when V <= B + S(W), where S(W) is
the time the machine itself stalled within W (tests/support/stall_probe.c: a thread per CPU at the daemons'
SCHED_FIFO priority, timing its own wake-ups; stalled_ms). So a check that is a timing bound says which
bound, its size, the value measured and when (CLOCK_MONOTONIC seconds); every other check is judged by its
own result alone. Nothing is ever run again.

The test side: CheckLog (used by tests/e2e/e2e.py and tests/faults/faultlib.py) prints, next to its
"FAIL what" line,

    rt-bound {"check": what, "bound_ms": B, "value_ms": V, "window": [T0, T1]}

for a failed bound, and, when the test ends with failures, one

    rt-checks {"failed": N, "bounds": K}

(K of the N failed checks were timing bounds). A C++ or shell test prints the same two lines. The wrapper
side: read_probe, decide, read_psi.
"""
import json
import time
from collections import namedtuple

BOUND_TAG = "rt-bound "
SUMMARY_TAG = "rt-checks "
RERUN_TAG = "rt-rerun "  # a test that ran a part of itself again says so (the wrapper lists it)


class Bound(namedtuple("Bound", "check bound_ms value_ms t0 t1")):
    """A timing bound that a check holds a measurement to: the bound and the value (ms) and the CLOCK_MONOTONIC
    window (s) over which the value was measured. A delay is a value; so is time lost over the window
    (periods missed or unanswered, counted in periods times the period)."""

    def line(self):
        return BOUND_TAG + json.dumps({"check": self.check, "bound_ms": round(self.bound_ms, 3),
                                       "value_ms": round(self.value_ms, 3), "window": [self.t0, self.t1]})

    def describe(self):
        return (f"{self.check!r}: bound {self.bound_ms:.3f} ms, measured {self.value_ms:.3f} ms, "
                f"window {self.t0:.3f}..{self.t1:.3f} s")


def bound(bound_ms, value_ms, window):
    """The bound of a check (pass as check(..., bound=bound(...))): `window` is (t0, t1) in
    CLOCK_MONOTONIC seconds (time.monotonic(); mono_of_wall_us converts a log's receive times)."""
    t0, t1 = window
    return Bound("", float(bound_ms), float(value_ms), float(min(t0, t1)), float(max(t0, t1)))


def mono_of_wall_us(us):
    """CLOCK_MONOTONIC seconds of a wall-clock time in microseconds since the epoch (lcm-logger's receive
    times and the real-time daemons' utime), by this moment's offset between the two clocks."""
    return us * 1e-6 - (time.time() - time.monotonic())


def summary_line(failed, bounds):
    return SUMMARY_TAG + json.dumps({"failed": failed, "bounds": bounds})


class CheckLog:
    """Checks of one test program: check() prints "ok   what" or "FAIL what" (and a failed bound's rt-bound
    line); finish() prints the outcome and the rt-checks summary and returns the exit status: 1 on a failed
    check, and 1 when no check ran at all (a test that asserts nothing must not pass)."""

    def __init__(self):
        self.ran = 0
        self.failures = []  # what
        self.bounds = 0

    def check(self, ok, what, bound=None):
        self.ran += 1
        print(("ok   " if ok else "FAIL ") + what, flush=True)
        if not ok:
            self.failures.append(what)
            if bound is not None:
                self.bounds += 1
                print(bound._replace(check=what).line(), flush=True)
        return ok

    def delivered(self, done, expected, period_ms, window, what):
        """Whether a real-time run delivered at least 90 % of the `expected` control periods `what` (the states
        answered there): a timing bound, since a stall of the machine takes periods from the run. A convergence
        within a wall-clock time is judged only on a run that delivered them; on a shorter one the failed bound
        itself decides (it holds only when the machine's stalls in the window account for the missing periods)."""
        ok = self.check(done >= 0.9 * expected,
                        f"the run delivered at least 90 % of the {expected:.0f} control periods {what}: {done}",
                        bound=bound(0.1 * expected * period_ms, (expected - done) * period_ms, window))
        if not ok:
            print(f"not judged: the convergence {what}, on {done} of {expected:.0f} periods", flush=True)
        return ok

    def finish_status(self):
        if self.ran == 0:
            print("FAIL no check ran", flush=True)
            return 1
        if self.failures:
            print(summary_line(len(self.failures), self.bounds), flush=True)
            return 1
        return 0


# --- the wrapper's side -----------------------------------------------------------------------------------

Stall = namedtuple("Stall", "cpu start ms")


class Probe(namedtuple("Probe", "info stalls")):
    """What stall_probe wrote: info (its key=value header: policy, priority, cpus, start, end, max_late_ms, ...)
    and its stalls."""

    def describe(self):
        i = self.info
        return f"probe at SCHED_{i.get('policy', '?').upper()} {i.get('priority', '?')} on {i.get('cpus', '?')} cpu(s)"


def _fields(words):
    out = {}
    for w in words:
        k, _, v = w.partition("=")
        out[k] = v
    return out


def read_probe(path):
    """Parses stall_probe's file; None when it is missing or has no header."""
    try:
        with open(path) as f:
            lines = f.read().splitlines()
    except OSError:
        return None
    info, stalls = None, []
    for line in lines:
        words = line.split()
        if not words:
            continue
        if words[0] == "probe":
            info = _fields(words[1:])
        elif words[0] == "stall":
            d = _fields(words[1:])
            stalls.append(Stall(int(d["cpu"]), float(d["start"]), float(d["ms"])))
    return None if info is None else Probe(info, stalls)


def read_psi(path="/proc/pressure/cpu"):
    """{"some": us, "full": us} totals of the kernel's CPU pressure stall information; None without PSI."""
    try:
        with open(path) as f:
            text = f.read()
    except OSError:
        return None
    out = {}
    for line in text.splitlines():
        words = line.split()
        if words:
            out[words[0]] = int(_fields(words[1:]).get("total", 0))
    return out


def parse_output(lines):
    """(bounds, summaries, reruns) from a test's output lines."""
    bounds, summaries, reruns = [], [], []
    for line in lines:
        line = line.rstrip("\n")
        for tag, dest in ((BOUND_TAG, bounds), (SUMMARY_TAG, summaries), (RERUN_TAG, reruns)):
            i = line.find(tag)
            if i < 0:
                continue
            try:
                d = json.loads(line[i + len(tag):])
            except ValueError:
                dest.append(None)  # malformed: never excused
                continue
            if dest is bounds:
                try:
                    w = d["window"]
                    dest.append(Bound(str(d["check"]), float(d["bound_ms"]), float(d["value_ms"]), float(w[0]), float(w[1])))
                except (KeyError, TypeError, ValueError, IndexError):
                    dest.append(None)
            else:
                dest.append(d)
    return bounds, summaries, reruns


def overlaps(stall, b):
    """True when the stall (from its missed deadline to the late wake-up) and the bound's window meet."""
    return stall.start <= b.t1 and stall.start + stall.ms * 1e-3 >= b.t0


def stalled_ms(b, stalls):
    """The machine's stall time within the bound's window, in ms: the length of the union of the stalls'
    intervals (each from its missed deadline to its late wake-up), clipped to the window, over every CPU.
    A moment counts once however many CPUs stalled in it; a stall on one CPU then one on the other both
    count, since a bound may be broken by the controller's CPU, then the plant's."""
    spans = sorted((max(s.start, b.t0), min(s.start + s.ms * 1e-3, b.t1)) for s in stalls)
    total, end = 0.0, None
    for lo, hi in spans:
        if hi <= lo:
            continue
        if end is None or lo > end:
            total += hi - lo
            end = hi
        elif hi > end:
            total += hi - end
            end = hi
    return total * 1e3


def allowance_ms(b, stalls):
    """What the bound allows: its own size plus the machine's stall time within its window."""
    return b.bound_ms + stalled_ms(b, stalls)


ROUNDING_MS = 0.0005  # the rt-bound line rounds to 1 us; the stalls' sum carries float error below that
Verdict = namedtuple("Verdict", "held reasons evidence")  # evidence: [(Bound, stalled ms)]


def decide(rc, lines, probe):
    """Whether a failed run (exit status rc, output lines) holds once the machine's own stalls are added
    to its timing bounds: only a run whose every failed check is a timing bound (its rt-checks summary says
    so, one rt-bound line each), and only when each failed bound's value is within the bound plus the
    stall time the probe recorded in the bound's window (allowance_ms). Nothing is run again."""
    if rc == 0:
        return Verdict(False, ["the run passed"], [])
    bounds, summaries, _ = parse_output(lines)
    if not summaries or None in summaries:
        return Verdict(False, ["the run failed without an rt-checks summary (an exception, a crash, a timeout, "
                               "or a check that is not a timing bound)"], [])
    try:
        failed = sum(int(s["failed"]) for s in summaries)
        nbounds = sum(int(s["bounds"]) for s in summaries)
    except (KeyError, TypeError, ValueError):
        return Verdict(False, ["a malformed rt-checks summary"], [])
    if None in bounds:
        return Verdict(False, ["a malformed rt-bound line"], [])
    if failed != nbounds:
        return Verdict(False, [f"{failed - nbounds} of the {failed} failed checks are not timing bounds"], [])
    if nbounds == 0 or nbounds != len(bounds):
        return Verdict(False, [f"the summary counts {nbounds} failed bounds, the output shows {len(bounds)}"], [])
    if probe is None:
        return Verdict(False, ["no record of the machine's stalls (the probe did not run or wrote nothing)"], [])
    reasons, evidence = [], []
    for b in bounds:
        stalled = stalled_ms(b, probe.stalls)
        if b.value_ms <= b.bound_ms + stalled + ROUNDING_MS:
            evidence.append((b, stalled))
            continue
        around = sorted((x for x in probe.stalls if overlaps(x, b._replace(t0=b.t0 - 0.1, t1=b.t1 + 0.1))),
                        key=lambda x: -x.ms)[:5]
        reasons.append(f"{b.describe()}; the machine stalled {stalled:.3f} ms in the window, so the bound "
                       f"allows {b.bound_ms + stalled:.3f} ms"
                       + ("; stalls within 0.1 s of it: " + ", ".join(f"{x.ms:.3f} ms from {x.start:.3f} s (cpu {x.cpu})"
                                                                      for x in sorted(around, key=lambda x: x.start))
                          if around else "; no stall within 0.1 s of it"))
    if reasons:
        return Verdict(False, reasons, evidence)
    return Verdict(True, [], evidence)


def evidence_text(b, stalled):
    return (f"{b.describe()} -- within the bound plus the machine's {stalled:.3f} ms of stalls in the window "
            f"({b.bound_ms + stalled:.3f} ms)")


def stall_summary(probe, threshold_ms=None):
    if probe is None:
        return "no stall record"
    st = probe.stalls
    lo = float(probe.info.get("threshold_us", 0)) / 1e3 if threshold_ms is None else threshold_ms
    if not st:
        return f"{probe.describe()}: no wake-up later than {lo:g} ms (latest {probe.info.get('max_late_ms', '?')} ms)"
    worst = max(st, key=lambda s: s.ms)
    over10 = sum(1 for s in st if s.ms > 10)
    return (f"{probe.describe()}: {len(st)} wake-ups later than {lo:g} ms ({over10} over 10 ms), longest "
            f"{worst.ms:.3f} ms from {worst.start:.3f} s on cpu {worst.cpu}")


def psi_summary(before, after, seconds):
    if before is None or after is None:
        return "no /proc/pressure/cpu"
    parts = []
    for k in ("some", "full"):
        if k in before and k in after:
            d = (after[k] - before[k]) / 1e3
            parts.append(f"{k} +{d:.0f} ms ({d / 10 / max(seconds, 1e-9):.1f} %)")
    return "cpu pressure " + ", ".join(parts) + f" over {seconds:.1f} s"
