#!/usr/bin/env python3
"""hdrac's model library against Pinocchio on the same URDF, at random configurations, for every robot in
robot/: forward kinematics (every link frame, the wrist point, the tool frame), the tool and wrist-point
Jacobians, Jdot qdot of both, Newton-Euler, the mass matrix, forward dynamics and both energies. Each must
agree to 1e-9 (absolute, SI units); the largest difference of each quantity is printed.

hdrac is called through its C API (libhdrac_robot_c.so, ctypes); Pinocchio (PyPI `pin`) builds its own model
from the URDF, with the joints off the chain root -> tool (the Panda's fingers) locked at 0, as hdrac holds
them. Run by ctest with the test venv's Python (tests/robot/requirements-pinocchio.txt):
  test_pinocchio.py LIBHDRAC_ROBOT_C.so URDF[:TOOL_LINK]...
"""
import ctypes
import os
import sys

import numpy as np
import pinocchio as pin

TOL = 1e-9
CONFIGS = 200
G = np.array([0.0, 0.0, -9.81])

D = ctypes.POINTER(ctypes.c_double)


def load_lib(path):
    lib = ctypes.CDLL(path)
    lib.hdrac_model_load_tool.restype = ctypes.c_void_p
    lib.hdrac_model_load_tool.argtypes = [ctypes.c_char_p, ctypes.c_char_p, ctypes.c_char_p, ctypes.c_int]
    lib.hdrac_model_free.argtypes = [ctypes.c_void_p]
    for name in ("hdrac_model_dof", "hdrac_model_wrist_frame"):
        getattr(lib, name).argtypes = [ctypes.c_void_p]
    return lib


class Hdrac:
    """The model through the C API; every call checked."""

    def __init__(self, lib, urdf, tool):
        self.lib = lib
        err = ctypes.create_string_buffer(512)
        self.m = lib.hdrac_model_load_tool(urdf.encode(), tool.encode(), err, len(err))
        if not self.m:
            raise SystemExit(f"hdrac cannot load {urdf}: {err.value.decode()}")
        self.n = lib.hdrac_model_dof(self.m)
        self.wrist = lib.hdrac_model_wrist_frame(self.m)

    def call(self, name, *args):
        conv = []
        for a in args:
            if isinstance(a, np.ndarray):
                conv.append(a.ctypes.data_as(D))
            elif isinstance(a, int):
                conv.append(ctypes.c_int(a))
            else:
                conv.append(a)
        rc = getattr(self.lib, name)(ctypes.c_void_p(self.m), *conv)
        if rc != 0:
            raise SystemExit(f"{name} returned {rc}")

    @staticmethod
    def vec(n):
        return np.zeros(n)

    def fk(self, q):
        p, R, w = self.vec(3), self.vec(9), self.vec(3)
        self.call("hdrac_model_fk", q, p, R, w)
        return p, R.reshape(3, 3), w

    def link_frame(self, q, i):
        p, R = self.vec(3), self.vec(9)
        self.call("hdrac_model_link_frame", q, i, p, R)
        return p, R.reshape(3, 3)

    def jacobians(self, q):
        J, Jw = self.vec(6 * self.n), self.vec(3 * self.n)
        self.call("hdrac_model_jacobian", q, J)
        self.call("hdrac_model_wrist_jacobian", q, Jw)
        return J.reshape(6, self.n), Jw.reshape(3, self.n)

    def jdot_qdot(self, q, qd):
        t, w = self.vec(6), self.vec(3)
        self.call("hdrac_model_jdot_qdot", q, qd, t, w)
        return t, w

    def rnea(self, q, qd, qdd):
        tau = self.vec(self.n)
        self.call("hdrac_model_inverse_dynamics", q, qd, qdd, G.copy(), tau)
        return tau

    def mass(self, q):
        M = self.vec(self.n * self.n)
        self.call("hdrac_model_mass_matrix", q, M)
        return M.reshape(self.n, self.n)

    def fd(self, q, qd, tau):
        qdd = self.vec(self.n)
        self.call("hdrac_model_forward_dynamics", q, qd, tau, G.copy(), qdd)
        return qdd

    def energy(self, q, qd):
        T, V = ctypes.c_double(), ctypes.c_double()
        self.call("hdrac_model_energy", q, qd, G.copy(), ctypes.byref(T), ctypes.byref(V))
        return T.value, V.value

    def close(self):
        self.lib.hdrac_model_free(ctypes.c_void_p(self.m))


def pinocchio_model(urdf, tool):
    full = pin.buildModelFromUrdf(urdf)
    fid = full.getFrameId(tool)
    if fid >= len(full.frames):
        raise SystemExit(f"Pinocchio finds no frame {tool} in {urdf}")
    chain = set(full.supports[full.frames[fid].parentJoint])
    locked = [j for j in range(1, full.njoints) if j not in chain]
    model = pin.buildReducedModel(full, locked, pin.neutral(full)) if locked else full
    model.gravity.linear = G
    return model, [full.names[j] for j in locked]


def compare(lib, urdf, tool, rng):
    h = Hdrac(lib, urdf, tool)
    model, locked = pinocchio_model(urdf, tool)
    data = model.createData()
    name = os.path.basename(urdf)
    if model.nq != h.n or model.nv != h.n:
        raise SystemExit(f"{name}: Pinocchio has nq={model.nq}, hdrac n={h.n}")
    fid = model.getFrameId(tool)
    wrist_joint = h.wrist + 1  # Pinocchio's joint 0 is the universe
    wrist_fid = model.getFrameId(model.names[wrist_joint])
    lo = np.maximum(model.lowerPositionLimit, -np.pi)
    hi = np.minimum(model.upperPositionLimit, np.pi)
    worst = {}

    def note(key, a, b):
        worst[key] = max(worst.get(key, 0.0), float(np.max(np.abs(np.asarray(a) - np.asarray(b)))))

    for _ in range(CONFIGS):
        q = rng.uniform(lo, hi)
        qd = rng.uniform(-2, 2, h.n)
        qdd = rng.uniform(-5, 5, h.n)
        # forward kinematics
        pin.forwardKinematics(model, data, q, qd, np.zeros(h.n))
        pin.updateFramePlacements(model, data)
        p, R, w = h.fk(q)
        note("tool pose", np.concatenate([p, R.ravel()]),
             np.concatenate([data.oMf[fid].translation, data.oMf[fid].rotation.ravel()]))
        note("wrist point", w, data.oMi[wrist_joint].translation)
        for i in range(1, h.n + 1):
            lp, lR = h.link_frame(q, i)
            note("link frames", np.concatenate([lp, lR.ravel()]),
                 np.concatenate([data.oMi[i].translation, data.oMi[i].rotation.ravel()]))
        # Jdot qdot: the classical acceleration at qdd = 0
        t, wa = h.jdot_qdot(q, qd)
        acc = pin.getFrameClassicalAcceleration(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
        note("tool Jdot qdot", t, np.concatenate([acc.linear, acc.angular]))
        accw = pin.getFrameClassicalAcceleration(model, data, wrist_fid, pin.LOCAL_WORLD_ALIGNED)
        note("wrist Jdot qdot", wa, accw.linear)
        # Jacobians
        J, Jw = h.jacobians(q)
        note("tool Jacobian", J, pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED))
        note("wrist Jacobian", Jw, pin.computeFrameJacobian(model, data, q, wrist_fid, pin.LOCAL_WORLD_ALIGNED)[:3])
        # dynamics
        tau = pin.rnea(model, data, q, qd, qdd)
        note("Newton-Euler", h.rnea(q, qd, qdd), tau)
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        note("mass matrix", h.mass(q), M)
        note("forward dynamics", h.fd(q, qd, tau), pin.aba(model, data, q, qd, tau))
        T, V = h.energy(q, qd)
        note("kinetic energy", T, pin.computeKineticEnergy(model, data, q, qd))
        note("potential energy", V, pin.computePotentialEnergy(model, data, q))
    h.close()
    return name, h.n, locked, worst


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    lib = load_lib(sys.argv[1])
    rng = np.random.default_rng(20261217)
    failed = passed = 0
    print(f"Pinocchio {pin.__version__}; {CONFIGS} random configurations per robot; max |hdrac - Pinocchio|:")
    for arg in sys.argv[2:]:
        urdf, _, tool = arg.partition(":")
        name, n, locked, worst = compare(lib, urdf, tool or "tool", rng)
        extra = f", locked in both: {', '.join(locked)}" if locked else ""
        print(f"{name} ({n} joints{extra})")
        for key, e in worst.items():
            ok = e <= TOL
            passed += ok
            failed += not ok
            print(f"  {key:18s} {e:.2e}{'' if ok else f'  FAIL (> {TOL:g})'}")
    print(f"{passed} passed, {failed} failed")
    return 1 if failed or not passed else 0  # comparing nothing is no pass


if __name__ == "__main__":
    sys.exit(main())
