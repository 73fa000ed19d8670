#!/usr/bin/env bash
# Coverage-guided fuzzing of hdrac's input surfaces with libFuzzer (tests/fuzz/, docs/testing.md "Fuzzing").
# Builds the harnesses with clang-14 (-fsanitize=fuzzer,address,undefined) in build-fuzz/, then for each
# harness: every file of tests/fuzz/corpus/<harness>/ and tests/fuzz/regressions/<harness>/ once, then
# FUZZ_SECONDS (default 300) of fuzzing from that corpus. New inputs go to build-fuzz/corpus/<harness>/,
# findings to build-fuzz/artifacts/<harness>/, each run's output to build-fuzz/logs/<harness>.log.
# Prints per harness the executions, the coverage (libFuzzer's "cov:", edges), the corpus and the findings;
# exits non-zero when any input crashed, leaked, ran out of memory or timed out.
# Usage: scripts/fuzz.sh [HARNESS...]   (default: all; FUZZ_SECONDS=N; FUZZ_JOBS=N ninja jobs, default 2)
set -uo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
HARNESSES=(udpm decode scenario urdf replay)
SECONDS_EACH=${FUZZ_SECONDS:-300}
B=build-fuzz

say() { echo "[fuzz] $*"; }
die() { echo "[fuzz] FAIL: $*" >&2; exit 1; }

[[ $SECONDS_EACH =~ ^[0-9]+$ && $SECONDS_EACH -gt 0 ]] || die "FUZZ_SECONDS must be a positive number of seconds"
(($#)) && HARNESSES=("$@")
for h in "${HARNESSES[@]}"; do
  [[ -f tests/fuzz/fuzz_$h.cpp ]] || die "no harness '$h' (tests/fuzz/fuzz_$h.cpp)"
done

# The toolchain: without it there is no fuzzing, and that is a failure, never a skip.
command -v clang-14 >/dev/null && command -v clang++-14 >/dev/null ||
  die "clang-14 is not installed; the fuzz harnesses need it (as root: apt-get install -y clang-14 libclang-rt-14-dev, or scripts/bootstrap.sh)"
ls /usr/lib/llvm-14/lib/clang/*/lib/linux/libclang_rt.fuzzer-x86_64.a >/dev/null 2>&1 ||
  die "libFuzzer is missing (libclang_rt.fuzzer of clang-14); as root: apt-get install -y libclang-rt-14-dev"
[[ -x .venv/bin/python ]] || die "no .venv (run scripts/bootstrap.sh first)"

if [[ ! -f $B/build.ninja ]]; then
  SITE=$(.venv/bin/python -c 'import lcm,os;print(os.path.dirname(os.path.dirname(lcm.__file__)))') ||
    die "the lcm wheel is not in .venv"
  mkdir -p $B
  CC=clang-14 CXX=clang++-14 cmake -S . -B $B -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DHDRAC_FUZZ=ON \
    -DBUILD_TESTING=OFF -DCMAKE_PREFIX_PATH="$SITE" -DHDRAC_VENV="$ROOT/.venv" >$B/.configure.log 2>&1 ||
    { cat $B/.configure.log >&2; rm -f $B/build.ninja; die "configuring $B/ failed"; }
fi
targets=()
for h in "${HARNESSES[@]}"; do targets+=("fuzz_$h"); done
ninja -C $B -j"${FUZZ_JOBS:-2}" "${targets[@]}" >$B/.build.log 2>&1 || { tail -40 $B/.build.log >&2; die "building the harnesses failed"; }
say "harnesses built in $B/bin (clang-14, -fsanitize=fuzzer,address,undefined)"

export UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1
failed=()
for h in "${HARNESSES[@]}"; do
  bin=$B/bin/fuzz_$h corpus=tests/fuzz/corpus/$h regress=tests/fuzz/regressions/$h
  log=$B/logs/$h.log art=$B/artifacts/$h/ work=$B/corpus/$h
  mkdir -p $B/logs "$art" "$work"
  [[ -d $corpus ]] && [[ -n $(ls -A "$corpus") ]] || die "$h: no seed corpus in $corpus/"
  : >"$log"
  problems=()
  # 1. every seed and every regression input once
  seeds=$(ls "$corpus" | wc -l)
  "$bin" -runs=0 -artifact_prefix="$art" "$corpus" >>"$log" 2>&1 || problems+=("a corpus input fails")
  regs=0
  if [[ -d $regress ]] && [[ -n $(ls -A "$regress") ]]; then
    regs=$(ls "$regress" | wc -l)
    "$bin" -artifact_prefix="$art" "$regress"/* >>"$log" 2>&1 || problems+=("a regression input fails")
  fi
  # 2. fuzzing from the corpus; new inputs into the work corpus (the first directory); libFuzzer stops at
  # the first finding and writes it to $art
  before=$(ls "$work" | wc -l)
  arts_before=$(ls "$art")
  "$bin" -max_total_time="$SECONDS_EACH" -print_final_stats=1 -timeout=10 -rss_limit_mb=2048 \
    -artifact_prefix="$art" "$work" "$corpus" >>"$log" 2>&1
  rc=$?
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | tail -1 | grep -o '[0-9]*$')
  rate=$(grep -o 'stat::average_exec_per_sec: *[0-9]*' "$log" | tail -1 | grep -o '[0-9]*$')
  cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1 | grep -o '[0-9]*$')
  seed_cov=$(grep 'INITED' "$log" | tail -1 | grep -o 'cov: [0-9]*' | grep -o '[0-9]*$')  # the corpora loaded, before fuzzing
  ft=$(grep -o 'ft: [0-9]*' "$log" | tail -1 | grep -o '[0-9]*$')
  if [[ -z $execs ]]; then  # a crash ends the run before the final stats
    execs=$(grep -oE '^#[0-9]+' "$log" | tail -1 | tr -d '#')
  fi
  new_artifacts() { comm -13 <(echo "$arts_before") <(ls "$art") | grep -c "^$1-"; }
  crashes=$(new_artifacts crash) leaks=$(new_artifacts leak) ooms=$(new_artifacts oom) timeouts=$(new_artifacts timeout)
  ((rc == 0)) || problems+=("fuzzing exited $rc")
  ((crashes + leaks + ooms + timeouts == 0)) || problems+=("findings")
  say "$(printf '%-9s %d seeds, %d regression inputs; %s s: %s executions (%s/s), cov %s edges (%s at the start), ft %s, +%d inputs; crashes %d, leaks %d, out-of-memory %d, timeouts %d' \
    "$h" "$seeds" "$regs" "$SECONDS_EACH" "${execs:-?}" "${rate:-?}" "${cov:-?}" "${seed_cov:-?}" "${ft:-?}" \
    $(($(ls "$work" | wc -l) - before)) "$crashes" "$leaks" "$ooms" "$timeouts")"
  if ((${#problems[@]})); then
    say "$h: FAILED (${problems[*]}); the output: $log; the inputs: $(ls "$art" | head -5 | sed "s|^|$art|" | tr '\n' ' ')"
    grep -m5 -E 'ERROR:|runtime error:|property failed|SUMMARY:' "$log" | sed 's/^/[fuzz]   /'
    failed+=("$h")
  fi
done
((${#failed[@]} == 0)) || die "${failed[*]}"
say "all ${#HARNESSES[@]} harnesses clean"
