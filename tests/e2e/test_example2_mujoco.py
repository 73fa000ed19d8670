"""Example 2 in lockstep through both daemons with the plant in MuJoCo (--engine mujoco), HDRAC and DARAC:
the same verdicts as on ODE (HDRAC rests at the boundary point nearest the target, 79.4 mm off, once
touching; DARAC keeps oscillating), each figure beside ODE's; bit-exact replay; two MuJoCo runs give
byte-identical payloads on every deterministic channel; the plant's config and the metrics name the engine
and its version. Then the plant's bad inputs: an unknown engine and a URDF MuJoCo cannot compile exit 2
with one line, before the bus is opened."""
import math
import os
import subprocess

from e2e import BIN, ROOT, check, deterministic, finish, launch, log_metrics, replay, workdir
from hdrac import config_t  # (after e2e, which puts the generated types on the path)
from hdrac_tools import channels as CH

d = workdir("example2_mujoco")
logs, m = {}, {}
for engine in ("ode", "mujoco"):
    for scheme in ("hdrac", "darac"):
        logs[engine, scheme] = f"{d}/example2-{scheme}-{engine}.lcmlog"
        check(launch("example2.yaml", logs[engine, scheme], "--scheme", scheme, "--engine", engine) == 0,
              f"{scheme} on {engine}: launch exits 0")
        m[engine, scheme] = log_metrics(logs[engine, scheme])

r = 0.1501  # the N = 0 circle's radius, d2 - d3: the boundary point nearest the target (-0.05, 0.05, 0.8)
nearest = (-r / math.sqrt(2), r / math.sqrt(2), 0.8)
for engine in ("ode", "mujoco"):
    h, a = m[engine, "hdrac"], m[engine, "darac"]
    dist = math.dist(h["final_wrist_center_m"], nearest)
    print(f"{engine}: hdrac final error {h['final_error_m'] * 1e3:.6f} mm, {dist * 1e3:.4f} mm from the boundary point, "
          f"touches {h['boundary_touches']}, RMS last 1 s {h['joint_speed_rms_last_1s_rad_s']:.3g} rad/s; darac RMS "
          f"{a['joint_speed_rms_last_1s_rad_s']:.3g} rad/s, N sign changes {a['n_sign_changes']}")
    check(h["engine"] == engine and a["engine"] == engine, f"{engine}: metrics name the engine ({h['engine']})")
    check(dist < 1e-4, f"{engine}: hdrac comes to rest within 0.1 mm of the boundary point nearest the target")
    check(abs(h["final_error_m"] - (0.1501 - math.hypot(0.05, 0.05))) < 1e-4, f"{engine}: hdrac's final error is 79.4 mm")
    check(h["boundary_touches"] == 1, f"{engine}: hdrac touches the boundary once ({h['boundary_touches']})")
    check(h["joint_speed_rms_last_1s_rad_s"] < 0.01, f"{engine}: hdrac's joint-speed RMS over the last second below 0.01 rad/s")
    check(a["joint_speed_rms_last_1s_rad_s"] > 1.0, f"{engine}: darac keeps oscillating (RMS over the last second above 1 rad/s)")
    check(a["n_sign_changes"] >= 4, f"{engine}: darac: repeated N sign changes at the boundary")
check(m["mujoco", "hdrac"]["engine_version"] == "4.2.0", f"the metrics give MuJoCo's version ({m['mujoco', 'hdrac']['engine_version']})")
diff = abs(m["mujoco", "hdrac"]["final_error_m"] - m["ode", "hdrac"]["final_error_m"])
print(f"hdrac's final error, MuJoCo - ODE: {diff:.3g} m")
check(diff < 1e-6, "hdrac's final error on the two engines within 1 um")

for scheme in ("hdrac", "darac"):
    rc, out, text = replay(logs["mujoco", scheme])
    check(rc == 0 and out.get("bit_identical") and out.get("compared", 0) > 900,
          f"{scheme} on mujoco: replay recomputes {out.get('compared')} commands bit for bit ({text.strip()[:200]})")

again = f"{d}/example2-hdrac-mujoco-again.lcmlog"
check(launch("example2.yaml", again, "--scheme", "hdrac", "--engine", "mujoco") == 0, "hdrac on mujoco again: launch exits 0")



p1, p2 = deterministic(logs["mujoco", "hdrac"]), deterministic(again)
check(len(p1.get((CH.STATE,), [])) == 1334 and len(p1.get((CH.COMMAND,), [])) == 1334,
      "the MuJoCo run has 1334 states and 1334 commands")
check(sorted(p1) == sorted(p2), f"both runs have the same channels ({sorted(p1)}, {sorted(p2)})")
for key in sorted(set(p1) | set(p2)):
    a1, a2 = p1.get(key, []), p2.get(key, [])
    check(len(a1) > 0 and a1 == a2, f"{'/'.join(key)}: two MuJoCo lockstep runs give byte-identical payloads "
                                    f"({len(a1)} and {len(a2)} messages)")
plant_cfg = [config_t.decode(x).text for x in p1.get((CH.CONFIG, "plant"), [])]
check(plant_cfg and '"engine": "mujoco", "engine_version": "4.2.0"' in plant_cfg[0], "the plant's config names MuJoCo 4.2.0")

# Bad input: one line on stderr, exit 2, nothing published (the plant fails before it opens the bus).
plant = os.path.join(BIN, "hdrac-plant")
example2 = os.path.join(ROOT, "scenarios", "example2.yaml")
bad_urdf = f"{d}/bad.urdf"
with open(os.path.join(ROOT, "robot", "puma560.urdf")) as f:
    text = f.read()
good = '<inertia ixx="0.0018" ixy="0" ixz="0" iyy="0.0018"'
check(good in text, "the PUMA's link 4 inertia is where the test expects it")
with open(bad_urdf, "w") as f:
    f.write(text.replace(good, '<inertia ixx="-0.0018" ixy="0" ixz="0" iyy="0.0018"'))
for what, args in (("an unknown engine", ["--engine", "bullet"]),
                   ("a URDF MuJoCo cannot compile", ["--engine", "mujoco", "--set", f"robot={bad_urdf}"])):
    r = subprocess.run([plant, "--config", example2, "--duration", "1", *args], capture_output=True, text=True, timeout=60)
    lines = r.stderr.strip().splitlines()
    print(f"{what}: exit {r.returncode}: {r.stderr.strip()}")
    check(r.returncode == 2 and len(lines) == 1 and "error" in lines[0] and not r.stdout,
          f"{what}: exit 2 with one line")
finish()
