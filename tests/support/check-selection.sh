#!/usr/bin/env bash
# check-selection.sh PROGRAM SUITE: a Check program (hdrac_check_main) fails, saying why, when its selection
# runs nothing: CK_RUN_SUITE naming no suite, CK_RUN_CASE naming no case of SUITE (a real suite), or a
# CK_INCLUDE_TAGS that no test has. And CK_RUN_SUITE=SUITE alone is a valid selection (checked with a tag
# that excludes every test, so nothing runs for long).
set -uo pipefail
prog=$1 suite=$2
bad=0
expect_fail() {  # expect_fail WHAT TEXT ENV...: PROGRAM with ENV exits non-zero and prints TEXT
  local what=$1 text=$2; shift 2
  local out rc
  out=$(env -u CK_RUN_SUITE -u CK_RUN_CASE -u CK_INCLUDE_TAGS -u CK_EXCLUDE_TAGS "$@" "$prog" 2>&1); rc=$?
  if [[ $rc -ne 0 && $out == *"$text"* ]]; then
    echo "ok   $what: exit $rc, \"$(grep -m1 -F "$text" <<<"$out")\""
  else
    echo "FAIL $what: exit $rc (expected non-zero with \"$text\"); output: $out"
    bad=1
  fi
}
expect_fail "an unknown suite" "CK_RUN_SUITE=no_such_suite names no suite" CK_RUN_SUITE=no_such_suite
expect_fail "an unknown case of suite $suite" "CK_RUN_CASE=no_such_case names no test case of suite $suite" \
  CK_RUN_SUITE="$suite" CK_RUN_CASE=no_such_case
expect_fail "an unknown case of any suite" "CK_RUN_CASE=no_such_case names no test case of any suite" CK_RUN_CASE=no_such_case
expect_fail "suite $suite with a tag no test has" "no test ran" CK_RUN_SUITE="$suite" CK_INCLUDE_TAGS=no_such_tag
exit $bad
