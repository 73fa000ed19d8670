"""The robot model of the C++ library (robot/, hdrac_robot) through its C API (model_c.h) and ctypes.

    m = RobotModel.load("robot/puma560.urdf")
    m.num_joints, m.effort                     # from the URDF
    poses = m.frames(q)                        # (num_joints + 1, 7): joint frames 1..n, then the tool
                                               # [x, y, z, qw, qx, qy, qz], base frame

The kinematics are the library's own (the ones the controller and the plant run); nothing is re-derived here.
"""
import ctypes
import json
import os

import numpy as np

from .paths import REPO_ROOT, ToolError, build_dir

DEFAULT_URDF = "robot/puma560.urdf"

_dbl_p = ctypes.POINTER(ctypes.c_double)
_lib = None


def library_path():
    return os.path.join(build_dir(), "lib", "libhdrac_robot_c.so")


def _load_library():
    global _lib
    if _lib is not None:
        return _lib
    path = library_path()
    if not os.path.isfile(path):
        raise ToolError(f"{path} is not built (the robot model's C API); run make build or set HDRAC_BUILD_DIR")
    lib = ctypes.CDLL(path)
    lib.hdrac_model_load.restype = ctypes.c_void_p
    lib.hdrac_model_load.argtypes = [ctypes.c_char_p, ctypes.c_char_p, ctypes.c_int]
    lib.hdrac_model_load_tool.restype = ctypes.c_void_p
    lib.hdrac_model_load_tool.argtypes = [ctypes.c_char_p, ctypes.c_char_p, ctypes.c_char_p, ctypes.c_int]
    lib.hdrac_model_free.argtypes = [ctypes.c_void_p]
    lib.hdrac_model_free.restype = None
    lib.hdrac_model_dof.argtypes = [ctypes.c_void_p]
    for name, n in (("hdrac_model_puma_geometry", 1), ("hdrac_model_limits", 3)):
        getattr(lib, name).argtypes = [ctypes.c_void_p] + [_dbl_p] * n
    lib.hdrac_model_fk.argtypes = [ctypes.c_void_p, _dbl_p, _dbl_p, _dbl_p, _dbl_p]
    lib.hdrac_model_frame.argtypes = [ctypes.c_void_p, _dbl_p, ctypes.c_int, _dbl_p, _dbl_p]
    lib.hdrac_model_jacobian.argtypes = [ctypes.c_void_p, _dbl_p, _dbl_p]
    _lib = lib
    return lib


def _ptr(a):
    return a.ctypes.data_as(_dbl_p)


def quaternions(R):
    """Unit quaternions (w, x, y, z) of rotation matrices R (..., 3, 3), w >= 0 (Shepperd's method)."""
    R = np.asarray(R, dtype=float)
    m00, m11, m22 = R[..., 0, 0], R[..., 1, 1], R[..., 2, 2]
    cands = np.stack([1 + m00 + m11 + m22, 1 + m00 - m11 - m22, 1 - m00 + m11 - m22, 1 - m00 - m11 + m22], -1)
    pick = np.argmax(cands, axis=-1)
    q = np.empty(R.shape[:-2] + (4,))
    d = {  # for each largest component: the four components times 4 * that component
        0: (cands[..., 0], R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]),
        1: (R[..., 2, 1] - R[..., 1, 2], cands[..., 1], R[..., 0, 1] + R[..., 1, 0], R[..., 0, 2] + R[..., 2, 0]),
        2: (R[..., 0, 2] - R[..., 2, 0], R[..., 0, 1] + R[..., 1, 0], cands[..., 2], R[..., 1, 2] + R[..., 2, 1]),
        3: (R[..., 1, 0] - R[..., 0, 1], R[..., 0, 2] + R[..., 2, 0], R[..., 1, 2] + R[..., 2, 1], cands[..., 3]),
    }
    for k, comps in d.items():
        sel = pick == k
        s = 0.5 / np.sqrt(cands[..., k][sel])
        for j in range(4):
            q[..., j][sel] = comps[j][sel] * s
    q *= np.where(q[..., :1] < 0, -1.0, 1.0)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


class RobotModel:
    """One URDF loaded by the C++ model library. Joint-indexed arrays have num_joints entries."""

    def __init__(self, handle, path):
        self._h = handle
        self.path = path
        lib = _load_library()
        self.num_joints = lib.hdrac_model_dof(handle)
        if self.num_joints <= 0:
            raise ToolError(f"{path}: the model library reports {self.num_joints} joints")
        n = self.num_joints
        self.lower, self.upper, self.effort = np.zeros(n), np.zeros(n), np.zeros(n)
        self._check(lib.hdrac_model_limits(handle, _ptr(self.lower), _ptr(self.upper), _ptr(self.effort)),
                    "limits")
        g = np.zeros(6)
        self.puma = None   # Figure 3's lengths when the chain has the PUMA 560's shape
        if lib.hdrac_model_puma_geometry(handle, _ptr(g)) == 0:
            self.puma = dict(zip(("d2", "b3", "d3", "b4", "d4", "h7"), g.tolist()))
        self._q = np.zeros(n)
        self._pos = np.zeros(3)
        self._rot = np.zeros(9)
        self._wrist = np.zeros(3)
        self._jac = np.zeros(6 * n)

    @classmethod
    def load(cls, path, tool_link=None):
        """The chain from the URDF's root link to tool_link (None: the link named "tool")."""
        lib = _load_library()
        err = ctypes.create_string_buffer(1024)
        if tool_link is None:
            h = lib.hdrac_model_load(os.fsencode(path), err, len(err))
        else:
            h = lib.hdrac_model_load_tool(os.fsencode(path), tool_link.encode(), err, len(err))
        if not h:
            raise ToolError(err.value.decode(errors="replace") or f"{path}: cannot load the robot model")
        return cls(h, path)

    def __del__(self):
        if getattr(self, "_h", None) and _lib is not None:
            _lib.hdrac_model_free(self._h)
            self._h = None

    def _check(self, rc, what):
        if rc != 0:
            raise ToolError(f"{self.path}: the model library's {what} failed (code {rc})")

    def _set_q(self, q):
        q = np.asarray(q, dtype=float)
        if q.shape != (self.num_joints,):
            raise ToolError(f"{self.path}: {self.num_joints} joints, but a configuration of {q.size} was given")
        self._q[:] = q

    def matrices(self, q):
        """(num_joints + 1) poses as (positions (n+1, 3), rotations (n+1, 3, 3)): joint frames 1..n (each
        turned by its q), then the tool frame; and the wrist centre (3,)."""
        lib = _load_library()
        self._set_q(q)
        n = self.num_joints
        pos, rot = np.zeros((n + 1, 3)), np.zeros((n + 1, 3, 3))
        qp, pp, rp = _ptr(self._q), _ptr(self._pos), _ptr(self._rot)
        for i in range(1, n + 1):
            self._check(lib.hdrac_model_frame(self._h, qp, i, pp, rp), "frame")
            pos[i - 1], rot[i - 1] = self._pos, self._rot.reshape(3, 3)
        self._check(lib.hdrac_model_fk(self._h, qp, pp, rp, _ptr(self._wrist)), "fk")
        pos[n], rot[n] = self._pos, self._rot.reshape(3, 3)
        return pos, rot, self._wrist.copy()

    def pose(self, q):
        """The tool frame: position (3,) and rotation matrix (3, 3), base frame."""
        lib = _load_library()
        self._set_q(q)
        self._check(lib.hdrac_model_fk(self._h, _ptr(self._q), _ptr(self._pos), _ptr(self._rot), None), "fk")
        return self._pos.copy(), self._rot.reshape(3, 3).copy()

    def jacobian(self, q):
        """The tool's geometric Jacobian (6, num_joints), rows [v; w], base frame."""
        lib = _load_library()
        self._set_q(q)
        self._check(lib.hdrac_model_jacobian(self._h, _ptr(self._q), _ptr(self._jac)), "jacobian")
        return self._jac.reshape(6, self.num_joints).copy()

    def frames(self, q):
        """(num_joints + 1, 7): [x, y, z, qw, qx, qy, qz] of joint frames 1..n and the tool, base frame."""
        pos, rot, _ = self.matrices(q)
        return np.hstack([pos, quaternions(rot)])


def urdf_of_config(config):
    """The URDF a run used, from its HDRAC_CONFIG (parsed): the `robot` key (a path, or a mapping with
    `urdf`), relative to the repository; else the recorded absolute `robot_path`; absent: the PUMA 560."""
    robot = (config or {}).get("robot")
    rel = robot.get("urdf") if isinstance(robot, dict) else robot
    candidates = []
    if isinstance(rel, str) and rel:
        candidates.append(rel if os.path.isabs(rel) else os.path.join(REPO_ROOT, rel))
    recorded = (config or {}).get("robot_path")
    if isinstance(recorded, str) and recorded:
        candidates.append(recorded)
    if not candidates:
        return os.path.join(REPO_ROOT, DEFAULT_URDF)
    for c in candidates:
        if os.path.isfile(c):
            return c
    raise ToolError(f"the robot of this run ({json.dumps(rel or recorded)}) is not on this machine "
                    f"(looked for {', '.join(candidates)})")
