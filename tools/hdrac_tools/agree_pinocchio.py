"""The Pinocchio reference of `hdrac agree`: ABA (pinocchio.aba) integrated by classical RK4 at the physics
step, each period's torque held over its steps. Run by the test venv's Python (.venv-test, tests/requirements.txt:
PyPI `pin`), which has no lcm: it reads one JSON object on stdin

    {"urdf": PATH, "tool_link": NAME, "gravity": [3], "dt": S, "substeps": K, "q0": [n], "qd0": [n],
     "torques": [[n], ...], "payload": KG}

and writes {"version": ..., "q": [[n], ...], "qd": [[n], ...]} (the start, then one row after each period)
on stdout. The model is Pinocchio's own from the URDF, the joints off the chain root -> tool_link (the
Panda's fingers) locked at 0, as hdrac's model holds them; a payload (kg, optional) is a point mass at the
tool frame."""
import json
import sys

import numpy as np
import pinocchio as pin
from rk4 import rk4_step  # (this directory: the script's)


def chain_model(urdf, tool, gravity):
    full = pin.buildModelFromUrdf(urdf)
    fid = full.getFrameId(tool)
    if fid >= len(full.frames):
        raise SystemExit(f"agree_pinocchio: no frame {tool} in {urdf}")
    chain = set(full.supports[full.frames[fid].parentJoint])
    locked = [j for j in range(1, full.njoints) if j not in chain]
    model = pin.buildReducedModel(full, locked, pin.neutral(full)) if locked else full
    model.gravity.linear = np.asarray(gravity, dtype=float)
    return model


def add_payload(model, tool, kg):
    """kg as a point mass at the tool frame, added to the inertia of the joint the frame rides on (Pinocchio's
    own spatial-inertia sum)."""
    frame = model.frames[model.getFrameId(tool)]
    model.inertias[frame.parentJoint] += pin.Inertia(kg, frame.placement.translation, np.zeros((3, 3)))


def main():
    job = json.load(sys.stdin)
    model = chain_model(job["urdf"], job["tool_link"], job["gravity"])
    if job.get("payload"):
        add_payload(model, job["tool_link"], float(job["payload"]))
    data = model.createData()
    q = np.array(job["q0"], dtype=float)
    qd = np.array(job["qd0"], dtype=float)
    if model.nq != q.size or model.nv != q.size:
        raise SystemExit(f"agree_pinocchio: Pinocchio's model has nq={model.nq}, the run {q.size} joints")
    dt, k = float(job["dt"]), int(job["substeps"])

    def f(q, qd, tau):
        return qd, pin.aba(model, data, q, qd, tau).copy()

    qs, qds = [q.tolist()], [qd.tolist()]
    for row in job["torques"]:
        tau = np.array(row, dtype=float)
        for _ in range(k):
            q, qd = rk4_step(f, q, qd, tau, dt)
        qs.append(q.tolist())
        qds.append(qd.tolist())
    json.dump({"version": pin.__version__, "q": qs, "qd": qds}, sys.stdout)
    return 0


if __name__ == "__main__":
    sys.exit(main())
