"""The robot a log ran: its URDF (named by the log's HDRAC_CONFIG) and the joint limits the tools draw and
measure against. Only the chain's limits are read here; the kinematics and dynamics are the C++ model
library's."""
import os
import xml.etree.ElementTree as ET

from .paths import ToolError

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DEFAULT_URDF = "robot/puma560.urdf"
DEFAULT_TOOL_LINK = "tool"
MOVING = ("revolute", "continuous")


def urdf_path(cfg):
    """The URDF of a parsed configuration (HDRAC_CONFIG): robot_path if it exists, else robot relative to
    the repository, else the PUMA 560."""
    cfg = cfg or {}
    robot = cfg.get("robot")
    if isinstance(robot, dict):  # robot: {urdf: ..., tool_link: ...}
        candidates = [robot.get("urdf_path"), robot.get("urdf")]
    else:
        candidates = [cfg.get("robot_path"), robot]
    for c in candidates:
        if not c:
            continue
        p = c if os.path.isabs(c) else os.path.join(ROOT, c)
        if os.path.isfile(p):
            return p
    return os.path.join(ROOT, DEFAULT_URDF)


def tool_link(cfg):
    robot = (cfg or {}).get("robot")
    if isinstance(robot, dict) and robot.get("tool_link"):
        return robot["tool_link"]
    return (cfg or {}).get("tool_link") or DEFAULT_TOOL_LINK


def chain_limits(path, tip=DEFAULT_TOOL_LINK):
    """[{name, type, lower, upper, effort, velocity}] of the moving joints from the root to link `tip`, in chain
    order. Raises ToolError on an unreadable file or a missing link."""
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError) as e:
        raise ToolError(f"{path}: cannot read the URDF ({e})")
    by_child = {}
    for j in root.iter("joint"):
        child = j.find("child")
        if child is not None:
            by_child[child.get("link")] = j
    if tip not in by_child:
        raise ToolError(f"{path}: no joint leads to link {tip!r}")
    chain, link = [], tip
    while link in by_child:
        j = by_child[link]
        if j.get("type") in MOVING:
            lim = j.find("limit")
            get = (lambda k: float(lim.get(k, "0"))) if lim is not None else (lambda k: 0.0)
            chain.append({"name": j.get("name"), "type": j.get("type"), "lower": get("lower"), "upper": get("upper"),
                          "effort": get("effort"), "velocity": get("velocity")})
        link = j.find("parent").get("link")
    return chain[::-1]


def log_limits(log):
    """The chain limits of the robot a log ran (its controller's, else its plant's configuration)."""
    cfg = log.config("controller") or log.config("plant") or {}
    return chain_limits(urdf_path(cfg), tool_link(cfg))
