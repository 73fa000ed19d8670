#!/usr/bin/env bash
# Runs the whole ctest suite (unit, replay, end-to-end, fault tests). Tests that use LCM put themselves
# into a private network namespace (tests/netns-run), so nothing here needs a multicast route.
set -euo pipefail
cd "$(dirname "$0")/.."
start=$(date +%s)
ctest --test-dir build --output-on-failure -j2 --timeout 600 -LE soak "$@"
echo "[test] suite took $(( $(date +%s) - start )) s"
