"""unittest.main for the Python test programs: the exit status is non-zero on a failure and also when no test
ran (none found or selected, or every one skipped): a test program that runs nothing must not pass.

A test that holds a measurement to a timing bound does not assert it: it calls timing_bound(), and a failed
bound is reported after the tests as rtevidence's "FAIL what" and rt-bound lines, with the rt-checks summary,
so that tests/rt-evidence judges it against the stalls the machine recorded in the bound's window
(docs/testing.md). Any other failure is reported in the summary as a failed check that is not a bound."""
import sys
import unittest

import rtevidence

_failed_bounds = []  # (what, rtevidence.Bound)


def timing_bound(ok, what, bound):
    """Records a timing bound (bound = rtevidence.bound(bound_ms, value_ms, window)); True when it held."""
    print(("ok   " if ok else "FAIL ") + what, file=sys.stderr, flush=True)
    if not ok:
        _failed_bounds.append((what, bound))
    return ok


def main():
    result = unittest.main(verbosity=2, exit=False).result
    if result.testsRun - len(result.skipped) == 0:
        print(f"FAIL no test ran ({result.testsRun} found, {len(result.skipped)} skipped)", file=sys.stderr, flush=True)
        sys.exit(1)
    others = len(result.failures) + len(result.errors)
    if _failed_bounds or others:
        for what, b in _failed_bounds:
            print("FAIL " + what, flush=True)
            print(b._replace(check=what).line(), flush=True)
        print(rtevidence.summary_line(others + len(_failed_bounds), len(_failed_bounds)), flush=True)
        sys.exit(1)
    sys.exit(0)
