#!/usr/bin/env bash
# End-to-end tests of hdrac-plant over real LCM, run inside tests/netns-run (private namespace) on the port
# in $URL. Usage: e2e.sh CASE; needs PLANT (hdrac-plant), CTL (plant_testctl), SRC (source dir), URL, WORK.
# The logged cases run the trio through tools/hdrac launch (hdrac-logger, hdrac-controller, this plant).
set -uo pipefail
case_name=$1
scen="$SRC/scenarios/example2.yaml"
mkdir -p "$WORK"
say() { echo "[e2e $case_name] $*"; }
die() { echo "[e2e $case_name] FAIL: $*" >&2; exit 1; }

# start_plant ARGS...: the plant in the background; its pid in $pp, stderr in $WORK/plant.err
start_plant() { "$PLANT" --lcm-url "$URL" "$@" 2>"$WORK/plant.err" & pp=$!; }
# wait_plant EXPECTED_RC [TIMEOUT_S]
wait_plant() {
  local want=$1 t=${2:-30} i=0
  while kill -0 "$pp" 2>/dev/null && (( i < t * 10 )); do sleep 0.1; i=$((i + 1)); done
  if kill -0 "$pp" 2>/dev/null; then kill -KILL "$pp"; die "the plant did not exit within ${t} s"; fi
  wait "$pp"; local rc=$?
  [[ $rc == "$want" ]] || { cat "$WORK/plant.err" >&2; die "plant exit code $rc, expected $want"; }
}
# stop_plant: SIGTERM, then it must exit 0 within 2 s
stop_plant() { kill -TERM "$pp"; wait_plant 0 2; }
# launch LOG ARGS...: example 2 through tools/hdrac launch with this plant; it must exit 0
launch() {
  local log=$1; shift
  HDRAC_PLANT_BIN="$PLANT" "$SRC/tools/hdrac" launch "$scen" --log "$log" --lcm-url "$URL" -q "$@" \
    || die "tools/hdrac launch $* failed"
}
# run_ctl ARGS...: the test controller, first, so it hears state 0; then the plant
ctl_bg() { "$CTL" --lcm-url "$URL" --urdf "$SRC/robot/puma560.urdf" "$@" & cp=$!; sleep 0.3; }
wait_ctl() { wait "$cp" || die "test controller failed"; }

case $case_name in
  lockstep_determinism)
    for run in a b; do
      ctl_bg --mode gravity --move 1 --states 333 --record "$WORK/states_$run.bin" --record-status "$WORK/status_$run.bin"
      start_plant --lockstep --duration 0.999 "$scen"
      wait_ctl
      wait_plant 0 30
    done
    sa=$(stat -c %s "$WORK/states_a.bin"); sb=$(stat -c %s "$WORK/states_b.bin")
    (( sa == 334 * (4 + 176) )) || die "run a recorded $sa bytes, expected 334 states of 176 B"
    cmp "$WORK/states_a.bin" "$WORK/states_b.bin" || die "HDRAC_STATE payloads differ between two lockstep runs"
    cmp "$WORK/status_a.bin" "$WORK/status_b.bin" || die "HDRAC_PLANT_STATUS payloads differ between two lockstep runs"
    (( $(stat -c %s "$WORK/status_a.bin") > 334 * 100 )) || die "too few plant statuses recorded"
    say "334 HDRAC_STATE payloads ($sa bytes) and their HDRAC_PLANT_STATUS byte-identical across two runs"
    ;;
  lockstep_resend_fault)
    ctl_bg --mode silent-after --at 10 --expect-resends 3
    start_plant --lockstep "$scen" --set plant.lockstep_timeout=0.05 --set plant.lockstep_resends=3
    wait_ctl
    wait_plant 3 10
    grep -q "fault: no valid command for state 10 after 3 resends" "$WORK/plant.err" || die "no fault line: $(cat "$WORK/plant.err")"
    say "fault line: $(grep fault "$WORK/plant.err")"
    ;;
  lockstep_drop_once)
    ctl_bg --mode drop-once --at 20 --states 100
    start_plant --lockstep --duration 0.3 "$scen" --set plant.lockstep_timeout=0.05
    wait_ctl
    wait_plant 0 10
    ;;
  validate_clip|validate_reject)
    action=${case_name#validate_}
    ctl_bg --mode validate --limit-action "$action"
    start_plant --lockstep "$scen" --set plant.enforce_torque_limits=true --set plant.torque_limit_action="$action"
    wait_ctl
    stop_plant
    ;;
  realtime_stale)
    ctl_bg --mode stale --stale-periods 3 --move 1 --rt 1
    start_plant --realtime "$scen"
    wait_ctl
    stop_plant
    grep -q "realtime" "$WORK/plant.err" || die "no start line"
    ;;
  realtime_rates)
    # 1 kHz (4 physics steps per period, stale after 3 periods) and 4 kHz (1 step; stale after 12 periods,
    # 3 ms: LCM's loopback p99 of ~0.8 ms exceeds 3 periods there): the stale-command brake at each rate,
    # the test controller under SCHED_FIFO like a real one.
    for spec in "0.001 0.00025 3" "0.00025 0.00025 12"; do
      set -- $spec
      ctl_bg --mode stale --stale-periods "$3" --move 1 --period "$1" --rt 1
      start_plant --realtime "$scen" --set controller.period="$1" --set plant.physics_step="$2" --set plant.stale_periods="$3"
      wait_ctl
      stop_plant
    done
    ;;
  prefix)
    # Two prefixes on one URL: the pair on A_ runs; a listener on the plain channels hears nothing.
    "$CTL" --lcm-url "$URL" --urdf "$SRC/robot/puma560.urdf" --mode count --seconds 1.2 --expect 0 & lp=$!
    ctl_bg --mode gravity --states 100 --channel-prefix A_
    start_plant --lockstep --duration 0.3 --channel-prefix A_ "$scen"
    wait_ctl
    wait_plant 0 10
    wait "$lp" || die "the unprefixed listener heard the A_ plant"
    ;;
  lockstep_logged)
    # A 2.1 s lockstep run: HDRAC_CONFIG at simulated 0, 1 and 2 s, utime = seq * period, states 0..700.
    launch "$WORK/run.lcmlog" --lockstep --duration 2.1
    PYTHONPATH="$LCMTYPES_PY" "$PYTHON" "$SRC/tests/plant/check_log.py" "$WORK/run.lcmlog" 0.003 2.1 --lockstep --states 701 || die "log check"
    ;;
  realtime_logged)
    # A real-time run of 2 s (the plant ends it).
    launch "$WORK/run.lcmlog" --realtime --duration 2
    PYTHONPATH="$LCMTYPES_PY" "$PYTHON" "$SRC/tests/plant/check_log.py" "$WORK/run.lcmlog" 0.003 1.99 || die "log check"
    ;;
  cli)
    "$PLANT" --help | grep -q -- "--channel-prefix" || die "--help"
    out=$("$PLANT" --bogus 2>&1); rc=$?
    [[ $rc == 2 && $(wc -l <<<"$out") == 1 ]] || die "bad flag: rc $rc, '$out'"
    out=$("$PLANT" --lcm-url "$URL" "$scen" --set plant.physics_step=0.0007 2>&1); rc=$?
    [[ $rc == 2 && $(wc -l <<<"$out") == 1 && $out == *physics_step* ]] || die "bad config: rc $rc, '$out'"
    out=$("$PLANT" --lcm-url "$URL" /nonexistent.yaml 2>&1); rc=$?
    [[ $rc == 2 && $(wc -l <<<"$out") == 1 ]] || die "missing file: rc $rc, '$out'"
    out=$("$PLANT" --lcm-url "$URL" "$scen" --set initial.position=[3,3,3] 2>&1); rc=$?
    [[ $rc == 2 && $(wc -l <<<"$out") == 1 && $out == *"out of reach"* ]] || die "unreachable start: rc $rc, '$out'"
    out=$("$PLANT" --lcm-url "udpm://300.1.2.3:7667?ttl=0" "$scen" 2>&1); rc=$?
    [[ $rc == 1 && $out == *"cannot open LCM"* ]] || die "bad LCM URL: rc $rc, '$out'"
    out=$("$PLANT" --lockstep --realtime 2>&1); rc=$?
    [[ $rc == 2 && $out == *exclude* ]] || die "conflicting modes: rc $rc, '$out'"
    # SIGINT in lockstep while waiting for a command: a clean exit 0.
    start_plant --lockstep "$scen"; sleep 0.5; kill -INT "$pp"; wait_plant 0 2
    say "help, bad flag, bad config, missing file, unreachable start, bad URL, conflicting modes, SIGINT: as specified"
    ;;
  *) die "unknown case" ;;
esac
say PASS
