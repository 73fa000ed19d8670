#!/usr/bin/env python3
"""Writes robot/puma560.urdf: the kinematics of Figure 3 of the paper and the PUMA 560 link inertias.

Kinematics: modified (Craig) DH as printed in Figure 3, each link Rx(beta) Tx(b) Rz(theta) Tz(d), the tool
Tz(h7) on frame 6; the base frame at the shoulder, z0 up.

Inertias: the PUMA 560 rigid-body parameters of Armstrong, Khatib and Burdick (1986), as compiled by Corke
and Armstrong-Helouvry (1994) and used by the Robotics Toolbox (model `puma560`, standard DH). They are given
in Corke's standard-DH link frames, so each link's centre of mass and inertia tensor is re-expressed here in
the paper's frame of the same physical link: Corke's joint angles that put the arm in the paper's q = 0 pose
are found by matching every joint axis, then X_i = inv(T_paper_i(0)) * T_corke_i(q_c) maps link i.
Run:  .venv/bin/python robot/derive/derive_puma560_urdf.py > robot/puma560.urdf
"""
import itertools
import numpy as np

# Figure 3
D2, B3, D3, B4, D4, H7 = 0.2435, 0.4318, 0.0934, 0.0203, 0.4331, 0.14
PAPER = [  # (beta, b, d) per link, theta = q_i
    (0.0, 0.0, 0.0),
    (-np.pi / 2, 0.0, D2),
    (0.0, B3, -D3),
    (np.pi / 2, -B4, D4),
    (-np.pi / 2, 0.0, 0.0),
    (np.pi / 2, 0.0, 0.0),
]

# Corke & Armstrong-Helouvry 1994, Robotics Toolbox puma560 (standard DH: d, a, alpha)
# Corke's lengths are 0.4318, 0.15005, 0.0203, 0.4318; they are replaced by Figure 3's (which differ by at
# most 1.3 mm) so that both sets of frames sit on the same axes and each centre of mass keeps its place in
# Corke's frame of its link.
CORKE_DH = [(0, 0, np.pi / 2), (0, B3, 0), (D2 - D3, B4, -np.pi / 2),
            (D4, 0, np.pi / 2), (0, 0, -np.pi / 2), (0, 0, 0)]
# Corke gives link 1 no mass: it turns only about its own (vertical) axis, so its mass and its inertia
# about horizontal axes never enter a joint torque. A physics engine needs a positive mass, so link 1 gets
# 1 kg on the joint-1 axis and 0.01 kg m^2 about the horizontal axes: no effect on any joint torque.
MASS = [1.0, 17.4, 4.8, 0.82, 0.34, 0.09]
COM = [[0, 0, 0], [-0.3638, 0.006, 0.2275], [-0.0203, -0.0141, 0.070],
       [0, 0.019, 0], [0, 0, 0], [0, 0, 0.032]]
INERTIA_DIAG = [[0.01, 0.35, 0.01], [0.13, 0.524, 0.539], [0.066, 0.086, 0.0125],
                [1.8e-3, 1.3e-3, 1.8e-3], [0.3e-3, 0.4e-3, 0.3e-3], [0.15e-3, 0.15e-3, 0.04e-3]]
# Joint limits (rad) of the PUMA 560 (Robotics Toolbox qlim), and peak torque limits (N m) at the joint.
QLIM_DEG = [(-160, 160), (-225, 45), (-45, 225), (-110, 170), (-100, 100), (-266, 266)]
TAU_MAX = [97.6, 186.4, 89.4, 24.2, 20.1, 21.3]
VEL_MAX = [8.0, 10.0, 10.0, 5.0, 5.0, 5.0]


def rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def tr(x, y, z):
    t = np.eye(4)
    t[:3, 3] = [x, y, z]
    return t


def paper_frames(q):
    t, out = np.eye(4), []
    for (beta, b, d), qi in zip(PAPER, q):
        t = t @ rx(beta) @ tr(b, 0, 0) @ rz(qi) @ tr(0, 0, d)
        out.append(t)
    return out


def corke_frames(q):
    t, out = np.eye(4), []
    for (d, a, alpha), qi in zip(CORKE_DH, q):
        t = t @ rz(qi) @ tr(0, 0, d) @ tr(a, 0, 0) @ rx(alpha)
        out.append(t)
    return out


def axes_paper(q):
    """Joint i's axis as (point, direction): z_i through O_i (modified DH)."""
    return [(f[:3, 3], f[:3, 2]) for f in paper_frames(q)]


def axes_corke(q):
    """Joint i's axis: z_{i-1} through O_{i-1} (standard DH)."""
    fr = [np.eye(4)] + corke_frames(q)[:-1]
    return [(f[:3, 3], f[:3, 2]) for f in fr]


def line_distance(a, b):
    (pa, da), (pb, db) = a, b
    if abs(abs(da @ db) - 1) > 1e-9:
        return np.inf
    r = pb - pa
    return np.linalg.norm(r - (r @ da) * da)


def find_corke_angles():
    """Corke's angles, multiples of pi/2, that put every joint axis on the paper's at q = 0."""
    ap = axes_paper(np.zeros(6))
    best = None
    for qc in itertools.product([0, np.pi / 2, np.pi, -np.pi / 2], repeat=6):
        ac = axes_corke(np.array(qc))
        err = max(line_distance(x, y) for x, y in zip(ap, ac))
        # the tool flange must also point the same way (fixes q4..q6 up to axis symmetry)
        fp, fc = paper_frames(np.zeros(6))[5], corke_frames(np.array(qc))[5]
        err += np.linalg.norm(fp[:3, 2] - fc[:3, 2])
        if best is None or err < best[0]:
            best = (err, np.array(qc))
    return best


def fmt(v):
    return " ".join(repr(float(x)) if abs(x) > 1e-12 else "0" for x in v)


def main():
    err, qc = find_corke_angles()
    assert err < 1e-9, f"no pose of Corke's model matches the paper's q=0 pose (err {err})"
    fp, fc = paper_frames(np.zeros(6)), corke_frames(qc)
    links = []
    for i in range(6):
        x = np.linalg.inv(fp[i]) @ fc[i]
        rot, off = x[:3, :3], x[:3, 3]
        com = rot @ np.array(COM[i]) + off
        inertia = rot @ np.diag(INERTIA_DIAG[i]) @ rot.T
        inertia[np.abs(inertia) < 1e-15] = 0.0
        links.append((com, inertia))

    print('<?xml version="1.0"?>')
    print('<!-- GENERATED by robot/derive/derive_puma560_urdf.py; edit that script, not this file. -->')
    print('<!--')
    print('  PUMA 560 as in Figure 3 of Lin and Wu, "Hybrid-damped resolved-acceleration control" (1997):')
    print('  modified (Craig) DH, link i = Rx(beta_i) Tx(b_i) Rz(q_i) Tz(d_i), tool Tz(h7) on frame 6;')
    print(f'  d2={D2} b3={B3} d3={D3} b4={B4} d4={D4} h7={H7} m. Root link "base" = Figure 3 frame 0,')
    print('  at the shoulder, z up. Link "link<i>" is frame i; the tool point is link "tool".')
    print('  Inertial data: Armstrong, Khatib and Burdick, "The explicit dynamic model and inertial parameters')
    print('  of the PUMA 560 arm", ICRA 1986, as compiled by Corke and Armstrong-Helouvry, "A search for')
    print('  consensus among model parameters reported for the PUMA 560 robot", ICRA 1994 (Robotics Toolbox')
    print('  puma560), re-expressed in the frames above. Corke places the same arm at this pose with')
    print(f'  q_corke = [{" ".join(f"{x:.6g}" for x in qc)}] rad, once Corke\'s lengths are replaced by Figure 3\'s (they differ')
    print('  by at most 1.3 mm: d4 0.4318 vs 0.4331, shoulder offset 0.15005 vs 0.1501); each centre of')
    print('  mass keeps its place in Corke\'s frame of its link.')
    print('  Left out: motor rotor inertia (Jm G^2 on the diagonal of M), gear ratios, viscous and Coulomb')
    print('  friction. Link 1 has no mass in Corke\'s data; it gets 1 kg on its own axis (and 0.01 kg m^2')
    print('  about horizontal axes) for the physics engine, which enters no joint torque.')
    print('  Limits: joint ranges of the Robotics Toolbox qlim; effort = peak joint torque, N m;')
    print('  velocity = rad/s. The paper assumes ideal actuators; hdrac records these limits as data.')
    print('-->')
    print('<robot name="puma560">')
    print('  <link name="base"/>')
    names = ["base"] + [f"link{i + 1}" for i in range(6)]
    for i in range(6):
        beta, b, d = PAPER[i]
        xyz = [b, -d * np.sin(beta), d * np.cos(beta)]
        com, inertia = links[i]
        lo, hi = np.radians(QLIM_DEG[i])
        print(f'  <joint name="joint{i + 1}" type="revolute">')
        print(f'    <parent link="{names[i]}"/>')
        print(f'    <child link="{names[i + 1]}"/>')
        print(f'    <origin xyz="{fmt(xyz)}" rpy="{fmt([beta, 0, 0])}"/>')
        print('    <axis xyz="0 0 1"/>')
        print(f'    <limit lower="{float(lo)!r}" upper="{float(hi)!r}" effort="{TAU_MAX[i]}" velocity="{VEL_MAX[i]}"/>')
        print('  </joint>')
        print(f'  <link name="{names[i + 1]}">')
        print('    <inertial>')
        print(f'      <origin xyz="{fmt(com)}" rpy="0 0 0"/>')
        print(f'      <mass value="{MASS[i]}"/>')
        print(f'      <inertia ixx="{inertia[0, 0]:.10g}" ixy="{inertia[0, 1]:.10g}" ixz="{inertia[0, 2]:.10g}"'
              f' iyy="{inertia[1, 1]:.10g}" iyz="{inertia[1, 2]:.10g}" izz="{inertia[2, 2]:.10g}"/>')
        print('    </inertial>')
        print('  </link>')
    print('  <joint name="tool_joint" type="fixed">')
    print('    <parent link="link6"/>')
    print('    <child link="tool"/>')
    print(f'    <origin xyz="0 0 {H7}" rpy="0 0 0"/>')
    print('  </joint>')
    print('  <link name="tool"/>')
    print('</robot>')


if __name__ == "__main__":
    main()
