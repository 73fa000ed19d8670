#!/usr/bin/env bash
# docs/results.md from fresh runs of the paper's five examples (private network namespace).
set -euo pipefail
cd "$(dirname "$0")/.."
exec tests/netns-run .venv/bin/python tools/make_results.py "$@"   # --paths, --engines: one part only
