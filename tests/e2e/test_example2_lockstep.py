"""Example 2 (target outside the workspace) in lockstep through both daemons and hdrac-logger, once with HDRAC
and once with DARAC: the paper's verdict in metrics, bit-exact replay of both logs, and lockstep
determinism (a second HDRAC run gives byte-identical payloads on every deterministic channel)."""
import math

from e2e import check, deterministic, finish, launch, log_metrics, replay, workdir
from hdrac_tools import channels as CH

d = workdir("example2_lockstep")
logs = {}
for scheme in ("hdrac", "darac"):
    logs[scheme] = f"{d}/example2-{scheme}.lcmlog"
    check(launch("example2.yaml", logs[scheme], "--scheme", scheme) == 0, f"{scheme}: launch exits 0")

h, a = log_metrics(logs["hdrac"]), log_metrics(logs["darac"])
# the boundary point nearest the target (-0.05, 0.05, 0.8): on the N = 0 circle, radius d2 - d3 = 0.1501 m
r = 0.1501
nearest = (-r / math.sqrt(2), r / math.sqrt(2), 0.8)
wc = h["final_wrist_center_m"]
dist = math.dist(wc, nearest)
print(f"hdrac: final wrist centre {wc}, {dist * 1e3:.4f} mm from the nearest boundary point, "
      f"joint-speed RMS last 1 s {h['joint_speed_rms_last_1s_rad_s']:.3g} rad/s, N sign changes {h['n_sign_changes']}")
print(f"darac: joint-speed RMS last 1 s {a['joint_speed_rms_last_1s_rad_s']:.3g} rad/s, "
      f"N sign changes {a['n_sign_changes']}, boundary touches {a['boundary_touches']}")
check(dist < 1e-4, "hdrac comes to rest within 0.1 mm of the boundary point nearest the target")
check(abs(h["final_error_m"] - (0.1501 - math.hypot(0.05, 0.05))) < 1e-4, "hdrac's final error is the 79.4 mm the paper predicts")
check(h["joint_speed_rms_last_1s_rad_s"] < 0.01, "hdrac: joint-speed RMS over the last second below 0.01 rad/s")
check(a["joint_speed_rms_last_1s_rad_s"] > 1.0, "darac keeps oscillating: joint-speed RMS over the last second above 1 rad/s")
check(a["n_sign_changes"] >= 4, "darac: repeated N sign changes at the boundary")
check(h["states_unanswered"] == 0 and a["states_unanswered"] == 0, "every state was answered")

for scheme, log in logs.items():
    rc, out, text = replay(log)
    check(rc == 0 and out.get("bit_identical") and out.get("compared", 0) > 900,
          f"{scheme}: replay recomputes {out.get('compared')} commands bit for bit ({text.strip()[:200]})")

again = f"{d}/example2-hdrac-again.lcmlog"
check(launch("example2.yaml", again, "--scheme", "hdrac") == 0, "hdrac again: launch exits 0")
# The plant ends the run itself (states 0..1333, the last one answered), so two runs carry the same messages,
# count for count and byte for byte, on every channel but HDRAC_TIMING (wall-clock figures). HDRAC_CONFIG
# has two publishers, whose order at the same simulated instant is a race: it is compared per source.



p1, p2 = deterministic(logs["hdrac"]), deterministic(again)
check(len(p1.get((CH.STATE,), [])) == 1334, "the first run has a state every 3 ms up to 4 s (1334)")
check(sorted(p1) == sorted(p2), f"both runs have the same channels ({sorted(p1)}, {sorted(p2)})")
total = 0
for key in sorted(set(p1) | set(p2)):
    a1, a2 = p1.get(key, []), p2.get(key, [])
    same = sum(1 for x, y in zip(a1, a2) if x == y)
    total += same
    check(len(a1) > 0 and a1 == a2, f"{'/'.join(key)}: two lockstep runs give byte-identical payloads "
                                    f"({len(a1)} and {len(a2)} messages, {same} identical)")
print(f"two runs: {total} messages on {len(p1)} channel/source lists byte-identical")
finish()
