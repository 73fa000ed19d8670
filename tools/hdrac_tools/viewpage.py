"""The 3D page's shared parts, below both the log view (view.py) and the live server (viewlive.py): the robot's
description for the page, and the page itself (its template, three.js and viewer.js inlined)."""
import importlib.util
import json
import os
import re

import numpy as np

from .paths import REPO_ROOT, ToolError
from .robotmodel import quaternions

VIEWER_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "viewer")
THREE_JS = ("meshcat", os.path.join("viewer", "dist", "main.min.js"))   # three.js r132 as MeshCat.THREE
LINK_RADIUS_PER_REACH = 0.035
FLOOR_BELOW_PER_REACH = 0.55


def three_js_source():
    package, rel = THREE_JS
    spec = importlib.util.find_spec(package)   # locates the package without importing it
    path = os.path.join(os.path.dirname(spec.origin), rel) if spec and spec.origin else None
    if not path or not os.path.isfile(path):
        raise ToolError(f"three.js ({package}/{rel}) is not installed in the venv; run make build "
                        f"(tools/requirements-nodeps.txt)")
    with open(path, encoding="utf-8") as f:
        code = f.read()
    notices = path + ".LICENSE.txt"   # the bundle's licence notices, which its first line points to
    if os.path.isfile(notices):
        with open(notices, encoding="utf-8") as f:
            code = "/* " + f.read().replace("*/", "* /") + " */\n" + code
    return code


def follows_path(config):
    """Whether a run's configuration (HDRAC_CONFIG's parsed text) gives the controller a trajectory."""
    node = config.get("trajectory") if isinstance(config, dict) else None
    kind = node.get("kind") if isinstance(node, dict) else None
    return kind not in (None, "none")


def rel_path(path):
    path = os.path.abspath(path)
    return os.path.relpath(path, REPO_ROOT) if path.startswith(REPO_ROOT + os.sep) else path


def robot_description(model, z_range=None):
    """What the page needs to draw a robot: its joint origins (each frame in the one before at q = 0, then
    the tool in the last frame), effort limits, sizes and, for the PUMA 560, the workspace boundary."""
    n = model.num_joints
    pos0, rot0, _ = model.matrices(np.zeros(n))
    origins = []
    prev_p, prev_R = np.zeros(3), np.eye(3)
    for i in range(n + 1):
        R_rel = prev_R.T @ rot0[i]
        p_rel = prev_R.T @ (pos0[i] - prev_p)
        origins.append(np.concatenate([p_rel, _quaternion(R_rel)]))
        prev_p, prev_R = pos0[i], rot0[i]
    reach = float(sum(np.linalg.norm(o[:3]) for o in origins[1:])) or 1.0
    floor = float(pos0[0][2] - FLOOR_BELOW_PER_REACH * reach)
    top = float(pos0[0][2] + reach)
    if z_range is not None:   # the heights a run reached: the floor below them, the boundary up to them
        floor = min(floor, float(z_range[0]) - 0.05 * reach)
        top = float(z_range[1]) + 0.1 * reach
    rest = np.hstack([pos0, [_quaternion(R) for R in rot0]])
    desc = {
        "name": os.path.splitext(os.path.basename(model.path))[0],
        "urdf": rel_path(model.path),
        "num_joints": n,
        "effort": model.effort.tolist(),
        "origins": [o.tolist() for o in origins],
        "rest": rest.ravel().tolist(),
        "reach": reach,
        "link_radius": LINK_RADIUS_PER_REACH * reach,
        "floor_z": floor,
        "boundary": None,
    }
    if model.puma is not None:
        # N = 0: the wrist centre on the cylinder about joint 1's axis whose radius is the shoulder offset
        desc["boundary"] = {"radius": abs(model.puma["d2"] - model.puma["d3"]), "point": pos0[0].tolist(),
                            "axis": rot0[0][:, 2].tolist(), "z_min": floor, "z_max": top}
    return desc


def _quaternion(R):
    return quaternions(np.asarray(R)[None])[0]


def _script_safe(text):
    return text.replace("</", "<\\/")


def render_page(data, title):
    with open(os.path.join(VIEWER_DIR, "page.html"), encoding="utf-8") as f:
        page = f.read()
    with open(os.path.join(VIEWER_DIR, "viewer.js"), encoding="utf-8") as f:
        app = f.read()
    parts = {"@TITLE@": title.replace("&", "&amp;").replace("<", "&lt;"),
             "@DATA@": _script_safe(json.dumps(data, separators=(",", ":"), allow_nan=False)),
             "@THREE@": _script_safe(three_js_source()), "@APP@": _script_safe(app)}
    # one pass over the template: a marker inside an inlined part is left alone
    return re.sub("@(TITLE|DATA|THREE|APP)@", lambda m: parts[m.group(0)], page)
