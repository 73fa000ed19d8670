"""tools/hdrac target: a new goal for the controlled point at run time, a jerk-limited move by default.

Without --step it sends HDRAC_TRAJECTORY, a waypoints block of that one point: the controller moves its
set-point there from where it is, with the set-point's velocity and acceleration (--from-rest: at rest), timed by Ruckig within the default Cartesian limits (3 m/s, 9 m/s^2,
4500 m/s^3 per axis), the orientation held; with --orientation the point is [x, y, z, qw, qx, qy, qz] and
the pose task turns R_d along the geodesic from the current one to it, in phase with the move (2.5 rad/s,
17 rad/s^2, 8500 rad/s^3). With --step it sends HDRAC_TARGET, the paper's step target
(with --orientation, the pose task's orientation too). The controller validates either (finite, within 100 m
of the base, unit quaternion to 1e-6) and uses it from its next tick on; a rejected one is counted in
HDRAC_STATUS.rejected and the old motion stays.
"""
import json
import argparse
import math
import time

from . import channels
from .launch import DEFAULT_LCM_URL, open_lcm
from .paths import ToolError, import_types


def parser():
    p = argparse.ArgumentParser(prog="hdrac target", description=__doc__.split("\n\n")[0],
                                epilog="Example: hdrac target 0 0.25 0.8   (a new wrist-centre target, m)")
    # (three positionals: argparse cannot print a tuple metavar of a positional)
    for axis in "xyz":
        p.add_argument(axis, type=float, metavar=axis.upper(),
                       help=f"{axis} of the controlled point's target, base frame, m (the wrist centre in the position task)")
    p.add_argument("--step", action="store_true",
                   help="a step target (HDRAC_TARGET), the paper's, instead of a jerk-limited move")
    p.add_argument("--orientation", nargs=4, type=float, metavar=("W", "X", "Y", "Z"),
                   help="target tool orientation, a unit quaternion (pose task): a move turns the tool to it, "
                        "--step makes it the step target's; without it a move keeps the current orientation (one "
                        "that replaces a turn brings the tool to rest on the orientation it had then) and a step "
                        "leaves it free")
    p.add_argument("--from-rest", action="store_true",
                   help="start the move at rest, not with the current set-point's velocity and acceleration")
    p.add_argument("--normalize", action="store_true", help="scale --orientation to unit norm before sending")
    p.add_argument("--repeat", type=int, default=1, metavar="N",
                   help="send it N times, 10 ms apart (LCM is lossy; the controller takes each, same target)")
    p.add_argument("--lcm-url", default=DEFAULT_LCM_URL, metavar="URL")
    p.add_argument("--channel-prefix", default="", metavar="P")
    return p


def orientation(a):
    """--orientation as the controller takes it: a unit quaternion (to 1e-6), or scaled to one by --normalize"""
    q = list(a.orientation)
    n = math.sqrt(sum(x * x for x in q))
    if not all(math.isfinite(x) for x in q) or n == 0:
        raise ToolError(f"--orientation {q}: not a quaternion")
    if a.normalize:
        return [x / n for x in q]
    if abs(n - 1) > 1e-6:
        raise ToolError(f"--orientation has norm {n:.9g}, the controller wants a unit quaternion "
                        "(to 1e-6); pass --normalize to scale it")
    return q


def message(a, types):
    t = types.cartesian_target_t()
    t.utime = int(time.time() * 1e6)
    t.position = [a.x, a.y, a.z]
    if a.orientation is not None:
        t.orientation = orientation(a)
        t.use_orientation = True
    else:
        t.orientation = [1.0, 0.0, 0.0, 0.0]
        t.use_orientation = False
    if not all(math.isfinite(x) for x in t.position):
        raise ToolError(f"position {list(t.position)}: not finite")
    return t


def move(a, types):
    if not all(math.isfinite(x) for x in (a.x, a.y, a.z)):
        raise ToolError(f"position {[a.x, a.y, a.z]}: not finite")
    point = [a.x, a.y, a.z] + (orientation(a) if a.orientation is not None else [])
    t = types.trajectory_t()
    t.utime = int(time.time() * 1e6)
    block = {"kind": "waypoints", "points": [point]}
    if a.from_rest:
        block["from_rest"] = True
    t.text = json.dumps(block)
    return t


def publish(a, channel, msg):
    """Publishes msg on channel a.repeat times, 10 ms apart."""
    lc = open_lcm(a.lcm_url)
    for i in range(a.repeat):
        if i:
            time.sleep(0.01)
        lc.publish(channel, msg.encode())


def main(argv):
    a = parser().parse_args(argv)
    if a.repeat < 1:
        raise ToolError("--repeat must be at least 1")
    types = import_types()
    times = f" x{a.repeat}" if a.repeat > 1 else ""
    if not a.step:
        msg = move(a, types)
        channel = a.channel_prefix + channels.TRAJECTORY
        publish(a, channel, msg)
        print(f"hdrac target: sent {channel} {msg.text}{times}")
        return 0
    msg = message(a, types)
    channel = a.channel_prefix + channels.TARGET
    publish(a, channel, msg)
    print(f"hdrac target: sent {channel} position {list(msg.position)}"
          + (f" orientation {list(msg.orientation)}" if msg.use_orientation else " (orientation free)") + times)
    return 0
