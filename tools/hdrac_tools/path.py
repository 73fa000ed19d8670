"""tools/hdrac path: publish one HDRAC_TRAJECTORY, a desired motion at run time.

FILE.yaml is a scenario (its trajectory: block is sent) or a trajectory block itself (kind: line, circle,
waypoints, whose points may carry the tool orientation [x, y, z, qw, qx, qy, qz], or samples;
scenarios/README.md). The controller replaces its current motion or step target with it from
its next tick, starting from its current set-point, with its velocity and acceleration unless the block
says from_rest: true (a block's from, from_orientation, from_velocity, from_acceleration and origin_utime
are the controller's); a block it refuses is counted in HDRAC_STATUS.rejected_out_of_range and the old motion stays.
"""
import argparse
import json
import os
import time

import yaml

from . import channels
from .launch import DEFAULT_LCM_URL, open_lcm
from .paths import ToolError, import_types

MAX_TEXT = 4000  # bytes: the controller's bound (state_gate.hpp, kMaxTrajectoryText)


def parser():
    p = argparse.ArgumentParser(prog="hdrac path", description=__doc__.split("\n\n")[0],
                                epilog="Example: hdrac path scenarios/path-through-hole.yaml")
    p.add_argument("file", metavar="FILE.yaml", help="a scenario with a trajectory: block, or the block itself")
    p.add_argument("--lcm-url", default=DEFAULT_LCM_URL, metavar="URL")
    p.add_argument("--channel-prefix", default="", metavar="P")
    return p


def block_of(path):
    try:
        with open(path) as f:
            data = yaml.safe_load(f)
    except (OSError, yaml.YAMLError) as e:
        raise ToolError(f"{path}: cannot read it as YAML ({e})")
    if isinstance(data, dict) and isinstance(data.get("trajectory"), dict):
        data = data["trajectory"]
    if not isinstance(data, dict) or "kind" not in data:
        raise ToolError(f"{path}: neither a trajectory block (kind: ...) nor a scenario with one")
    data = {k: v for k, v in data.items() if k not in ("from", "from_orientation", "from_velocity",
                                                "from_acceleration", "origin_utime")}  # the controller's
    if data.get("kind") == "samples" and "samples" not in data and isinstance(data.get("file"), str):
        data["samples"] = samples_of(os.path.join(os.path.dirname(os.path.abspath(path)), data["file"]))
    return data


def samples_of(csv):
    """The rows of a samples file, sent inline (the controller opens no file named on the bus; it checks them)."""
    rows = []
    try:
        with open(csv) as f:
            for no, line in enumerate(f, 1):
                line = line.strip()
                if not line or line.startswith("#"):
                    continue
                try:
                    rows.append([float(x) for x in line.split(",")])
                except ValueError:
                    raise ToolError(f"{csv} line {no}: not a row of numbers")
    except OSError as e:
        raise ToolError(f"{csv}: cannot read it ({e})")
    return rows


def main(argv):
    a = parser().parse_args(argv)
    block = block_of(a.file)
    text = json.dumps(block, separators=(", ", ": "))
    if len(text.encode()) > MAX_TEXT:
        raise ToolError(f"{a.file}: the block is {len(text.encode())} bytes as JSON, more than {MAX_TEXT}")
    msg = import_types().trajectory_t()
    msg.utime = int(time.time() * 1e6)
    msg.text = text
    lc = open_lcm(a.lcm_url)
    channel = a.channel_prefix + channels.TRAJECTORY
    lc.publish(channel, msg.encode())
    print(f"hdrac path: sent {channel} {text}")
    return 0
