"""unittest.main for the Python test programs: the exit status is non-zero on a failure and also when no test
ran (none found or selected, or every one skipped): a test program that runs nothing must not pass."""
import sys
import unittest


def main():
    result = unittest.main(verbosity=2, exit=False).result
    if result.testsRun - len(result.skipped) == 0:
        print(f"FAIL no test ran ({result.testsRun} found, {len(result.skipped)} skipped)", file=sys.stderr, flush=True)
        sys.exit(1)
    sys.exit(0 if result.wasSuccessful() else 1)
