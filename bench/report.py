#!/usr/bin/env python3
"""bench/report.py BENCH.json: the Markdown table of an hdrac-bench report (figure, value, baseline, ratio),
as docs/benchmarks.md shows it. Prints to stdout."""
import json
import sys


def us(x):
    return "—" if x is None else (f"{x:.3g} µs" if x < 100 else f"{x:.0f} µs")


def r(x):
    return "—" if x is None else f"{x:.2f}"


def pct(s):
    return f"{us(s.get('p50_us'))} / {us(s.get('p99_us'))} / {us(s.get('max_us'))}"


def main():
    d = json.load(open(sys.argv[1]))
    out = []
    if "machine" not in d:   # the tools section on its own (hdrac bench --only tools)
        tools_table(d.get("tools", {}), out)
        print("\n".join(out))
        return
    m = d["machine"]
    out.append(f"Machine: {m['cpu_model']}, {m['online_cpus']} CPUs ({'VM' if m.get('hypervisor') else 'bare metal'}), "
               f"{m['kernel']}{' PREEMPT_RT' if m.get('preempt_rt') else ''}, {m.get('os', '')}; "
               f"{m.get('compiler', '')}, {m.get('build_type', '')}; Eigen {m.get('eigen')}, KDL {m.get('orocos_kdl')}, "
               f"LCM {m.get('lcm')}. Load average at start: {m.get('loadavg_at_start')}. Run {m.get('date_utc')}, "
               f"{d.get('wall_seconds', 0):.0f} s{' (--quick)' if d.get('quick') else ''}.")
    out.append("")
    t = d.get("controller_tick", {})
    if t.get("ok"):
        out.append(f"### Controller tick ({t['ticks_per_case']} ticks per case over {t['configurations']['count']} "
                   f"configurations, {t['configurations']['min_singularity_param_below_delta_0.02']} of them with "
                   f"min(|M|,|N|,|S5|) < δ = 0.02)")
        out.append("")
        out.append("| scheme | form | task | hdrac p50 / p99 / max | KDL peer p50 / p99 / max | ratio p50 | ratio p99 |")
        out.append("|---|---|---|---|---|---|---|")
        for c in t["cases"]:
            rr = c["ratio_hdrac_over_peer"]
            out.append(f"| {c['scheme']} | {c['variant']} | {c['task']} | {pct(c['hdrac'])} | {pct(c['kdl_peer'])} | "
                       f"{r(rr['p50'])} | {r(rr['p99'])} |")
        a = t["allocations"]
        out.append("")
        out.append(f"Heap allocations in {a['hdrac_ticks']} timed hdrac ticks: **{a['hdrac_core_tick']}** "
                   f"(KDL peer: {a['kdl_peer_tick']}). hdrac vs KDL torques agree to "
                   f"{t['max_rel_torque_diff_vs_peer']:.1e} (relative); model routines to "
                   f"{t['peer_agreement']['rne_torque_Nm']:.1e} N·m.")
        out.append("")
        comp = t["components"]
        out.append("| routine (ns per call, p50) | hdrac | KDL | ratio |")
        out.append("|---|---|---|---|")
        for k in ("forward_kinematics", "tool_jacobian_with_fk", "tool_jdot_qdot_with_fk", "inverse_dynamics_rne"):
            c = comp[k]
            out.append(f"| {k} | {c['hdrac_ns']:.0f} | {c['kdl_ns']:.0f} | {r(c['ratio'])} |")
        out.append(f"| Eigen JacobiSVD 6×6, full U V / values only | {comp['eigen_jacobisvd_6x6_full_uv_ns']:.0f} / "
                   f"{comp['eigen_jacobisvd_6x6_values_only_ns']:.0f} | — | — |")
        out.append(f"| KDL ChainIkSolverVel_wdls (reference) | — | {comp['kdl_chainiksolvervel_wdls_ns']:.0f} | — |")
        out.append("")
        ls = t.get("limits_scale")
        if ls:
            out.append("The dddlsm form with `controller.limits: scale` (`limits_scale`: scale and ignore on the same inputs, "
                       "blocks of 1 000 ticks alternating). The pose task's HDRAC and DRRAC rows carry the 6×6 "
                       "eigen-solve of the bound's direction (docs/control-laws.md):")
            out.append("")
            out.append("| scheme | form | task | scale p50 / p99 | ignore p50 / p99 |")
            out.append("|---|---|---|---|---|")
            for c in ls["cases"]:
                if c["variant"] != "dddlsm":
                    continue
                out.append(f"| {c['scheme']} | {c['variant']} | {c['task']} | {us(c['scale']['p50_us'])} / "
                           f"{us(c['scale']['p99_us'])} | {us(c['ignore']['p50_us'])} / {us(c['ignore']['p99_us'])} |")
            out.append("")
    out.append("### Figures against their baselines")
    out.append("")
    out.append("| figure | value | baseline (same run) | ratio |")
    out.append("|---|---|---|---|")
    rt = d.get("round_trip", {})
    if rt.get("ok"):
        rr = rt["ratio_controller_over_raw"]
        out.append(f"| round trip state → command through hdrac-controller (lockstep), p50 / p99 / max | "
                   f"{pct(rt['controller'])} | raw LCM ping-pong {rt['state_bytes']} B / {rt['command_bytes']} B: "
                   f"{pct(rt['raw_lcm_ping_pong'])} | {r(rr['p50'])} / {r(rr['p99'])} / {r(rr['max'])} |")
        if rt.get("bare_udp_ping_pong"):
            rb = rt["ratio_controller_over_bare_udp"]
            out.append(f"| · against the floor of the kernel path, p50 / p99 / max | {pct(rt['controller'])} | bare UDP "
                       f"ping-pong over loopback, the same datagram sizes: {pct(rt['bare_udp_ping_pong'])} | "
                       f"{r(rb['p50'])} / {r(rb['p99'])} / {r(rb['max'])} |")
            rl = rt["ratio_raw_lcm_over_bare_udp"]
            out.append(f"| · raw LCM ping-pong against bare UDP, p50 / p99 / max | {pct(rt['raw_lcm_ping_pong'])} | "
                       f"{pct(rt['bare_udp_ping_pong'])} | {r(rl['p50'])} / {r(rl['p99'])} / {r(rl['max'])} |")
        ov = rt.get("controller_own_view")
        if ov:
            out.append(f"| · inside the controller (HDRAC_TIMING): compute / arrival → command published, p50 | "
                       f"{us(ov['compute']['p50_us'])} / {us(ov['arrival_to_publish']['p50_us'])} | | |")
        a = rt["controller_steady_state_allocations"]
        if a.get("ok"):
            out.append(f"| hdrac-controller heap allocations over {a['ticks']} lockstep round trips (loop thread) | "
                       f"**{a['main_thread']}** | 0 | — |")
        p = rt["peak_rss_kb"]
        out.append(f"| hdrac-controller peak RSS (lockstep) | {p['hdrac_controller_lockstep']} kB | bare LCM C process "
                   f"{p['raw_lcm_pong']} kB | {r(p['ratio'])} |")
    ls = d.get("lockstep", {})
    if ls.get("ok"):
        s = ls["speed"]
        b = s["bounds_sim_s_per_wall_s"]
        pp = s["per_period"]
        rd = s.get("rounds", {})
        out.append(f"| lockstep speed with hdrac-logger, example 2 for {rd.get('simulated_s', 0):g} simulated s, median of "
                   f"{len(rd.get('with_logger', []))} runs | {s['sim_s_per_wall_s']:.1f} sim s / wall s | "
                   f"bound with raw LCM + compute + physics: {b.get('raw_lcm_plus_compute_plus_physics') or 0:.1f}; "
                   f"no LCM: {b['no_lcm_compute_plus_physics_p50']:.1f} | "
                   f"{r(b.get('ratio_achieved_over_raw_lcm_bound'))} / {r(b['ratio_achieved_over_no_lcm'])} |")
        if s.get("sim_s_per_wall_s_without_logger") is not None:
            out.append(f"| lockstep speed, the two daemons without a logger (runs alternating with those above) | "
                       f"{s['sim_s_per_wall_s_without_logger']:.1f} sim s / wall s | with the logger (above): "
                       f"{s['sim_s_per_wall_s']:.1f} | {r(s['sim_s_per_wall_s'] / s['sim_s_per_wall_s_without_logger'])} |")
        ar = s.get("allocation_run")
        if ar:
            out.append(f"| · the run below ({s['periods']} periods, under the counting allocator, watched through LCM) | "
                       f"{ar['sim_s_per_wall_s']:.1f} sim s / wall s | | |")
        out.append(f"| · per period, p50 / p99 / max: whole | {pct(pp['whole_period'])} | | |")
        out.append(f"| · controller leg (state → command, logger's view) | {pct(pp['controller_leg_state_to_command'])} | | |")
        out.append(f"| · plant leg (command → next state) | {pct(pp['plant_leg_command_to_next_state'])} | | |")
        out.append(f"| · controller compute (HDRAC_TIMING) | {pct(pp['controller_compute'])} | | |")
        out.append(f"| · controller, state arrival → command published (HDRAC_TIMING) | "
                   f"{pct(pp['controller_arrival_to_publish'])} | | |")
        out.append(f"| · physics, {pp['physics_substeps']} ODE steps per period (timed in the bench) | "
                   f"{pct(pp['physics_step_period'])} | | |")
        sh = pp["share_of_mean_period"]
        out.append(f"| · share of the mean period: physics / compute / LCM and the rest | "
                   f"{sh['physics']:.0%} / {sh['controller_compute']:.0%} / {sh['lcm_messaging_and_rest']:.0%} | | |")
        sh = pp.get("share_of_p50_period")
        if sh:
            out.append(f"| · share of the median period: physics / compute / LCM and the rest | "
                       f"{sh['physics']:.0%} / {sh['controller_compute']:.0%} / {sh['lcm_messaging_and_rest']:.0%} | | |")
        rp = ls["replay"]
        out.append(f"| replay throughput (hdrac-replay --json on {rp.get('states', 0)} states, p50 of {rp.get('runs', 1)} runs, bit-identical: "
                   f"{str(rp['bit_identical']).lower()}) | "
                   f"{rp['hdrac_replay_states_per_s']:.0f} states/s | the bare tick (ControllerNode::tick, command only) alone: "
                   f"{rp['node_tick_only_states_per_s']:.0f} states/s | {r(rp['ratio_replay_over_node_tick'])} |")
        mem = ls["memory"]
        pk = mem["peak_rss_kb"]
        out.append(f"| peak RSS hdrac-controller / hdrac-plant (lockstep example 2) | {pk['hdrac_controller']} kB / "
                   f"{pk['hdrac_plant']} kB | bare LCM C process {pk.get('bare_lcm_process', '—')} kB | "
                   f"{r(pk.get('ratio_controller_over_bare'))} / {r(pk.get('ratio_plant_over_bare'))} |")
        for who in ("hdrac_controller", "hdrac_plant"):
            a = mem["steady_state_allocations"][who]
            if a.get("ok"):
                out.append(f"| {who.replace('_', '-')} heap allocations, lockstep loop thread, "
                           f"{a['window_simulated_s']:.1f} simulated s (~{a['window_periods_approx']} periods) | "
                           f"**{a['main_thread']}** | 0 | — |")
    jt = d.get("jitter", {})
    if jt.get("ok"):
        for x in jt["rates"]:
            rr = x.get("ratio_controller_over_cyclictest") or {}
            out.append(f"| wake-up lateness, hdrac-controller --realtime at {x['rate_hz']} Hz "
                       f"({x['controller_ticks_reported']} ticks, {x['controller_overruns_in_window']} overruns), "
                       f"p50 / p99 / max | {pct(x['controller_lateness'])} | cyclictest -i {x['interval_us']} "
                       f"-p {jt['priority']} -m: {pct(x['cyclictest']) if x.get('cyclictest') else '—'} | "
                       f"{r(rr.get('p50'))} / {r(rr.get('p99'))} / {r(rr.get('max'))} |")
            if x.get("cyclictest_late_by_an_interval_per_1000") is not None:
                out.append(f"| overruns per 1000 periods, hdrac-controller --realtime at {x['rate_hz']} Hz | "
                           f"{x['controller_overruns_per_1000_periods']:.2f} | cyclictest wake-ups late by an interval "
                           f"per 1000: {x['cyclictest_late_by_an_interval_per_1000']:.2f} | "
                           f"{r(x.get('ratio_overruns_over_cyclictest_late'))} |")
            if x.get("controller_states_unanswered_per_1000") is not None:
                out.append(f"| states unanswered per 1000, hdrac-controller --realtime at {x['rate_hz']} Hz "
                           f"({x['controller_states_judged_in_window']} judged) | "
                           f"{x['controller_states_unanswered_per_1000']:.2f} | — | — |")
            a = x["controller_loop_allocations"]
            if a.get("ok"):
                out.append(f"| hdrac-controller heap allocations, real-time loop thread at {x['rate_hz']} Hz, "
                           f"{a['window_s']:.0f} s | **{a['main_thread']}** | 0 | — |")
    sc = d.get("scaling", {})
    if sc.get("ok"):
        out.append("")
        out.append(f"### N real-time pairs at 1 kHz on one host ({sc['window_s']:.0f} s each, cyclictest beside them)")
        out.append("")
        out.append("| N pairs | missed periods, total / worst pair (of periods per pair) | lateness p50 / p99 all pairs "
                   "| p99 worst pair | cyclictest beside: p50 / p99 / max | ratio p99 worst pair / cyclictest |")
        out.append("|---|---|---|---|---|---|")
        for x in sc["pairs"]:
            cy = x.get("cyclictest_beside") or {}
            la = x["lateness_all_pairs"]
            out.append(f"| {x['n']} | {x['missed_periods_total']} / {x['missed_periods_worst_pair']} "
                       f"({x['periods_in_window_per_pair']}) | {us(la.get('p50_us'))} / {us(la.get('p99_us'))} | "
                       f"{us(x['lateness_p99_worst_pair_us'])} | {us(cy.get('p50_us'))} / {us(cy.get('p99_us'))} / "
                       f"{us(cy.get('max_us'))} | {r(x.get('ratio_lateness_p99_worst_pair_over_cyclictest'))} |")
    tools_table(d.get("tools", {}), out)
    print("\n".join(out))


def tools_table(tl, out):
    """The tools section: each tool's wall time, CPU time (when the report has it) and peak RSS per log length,
    and the growth from the first to the last length."""
    if not tl.get("tools"):
        return
    logs = tl["logs"]
    out.append("")
    sizes = "; ".join(f"{x['minutes']:g} min, {x['bytes'] / 1e6:.0f} MB" for x in logs)
    out.append(f"### Log tools on 1 kHz logs ({sizes}; {tl['source']} repeated)")
    out.append("")
    cpu = all("cpu_s" in x for t in tl["tools"].values() for x in t["runs"])
    head = " | ".join(f"{x['minutes']:g} min: {'wall s / CPU s' if cpu else 's'} / MiB" for x in logs)
    out.append(f"| tool | {head} | time ratio | RSS ratio | length ratio |")
    out.append("|---|" + "---|" * (len(logs) + 3))
    for name, t in tl["tools"].items():
        cells = " | ".join(f"{x['wall_s']:.1f} / " + (f"{x['cpu_s']:.1f} / " if cpu else "")
                           + f"{x['peak_rss_mib']:.0f}" + ("" if not x["exit"] else " (failed)") for x in t["runs"])
        out.append(f"| {name} | {cells} | {r(t['time_ratio'])} | {r(t['rss_ratio'])} | {t['length_ratio']:g} |")


if __name__ == "__main__":
    main()
