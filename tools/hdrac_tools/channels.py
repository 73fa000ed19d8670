"""The LCM channel names, read from lcmtypes/channels.txt (the one list; C++ has <hdrac/channels.hpp>).

    from . import channels
    channels.STATE                    # "HDRAC_STATE"
    channels.TYPES[channels.STATE]    # "joint_state_t"
    channels.pattern("A_")            # "A_HDRAC_.*", the LCM regex of every channel under a prefix
"""
import os
import re

from .paths import REPO_ROOT

SOURCE = os.path.join(REPO_ROOT, "lcmtypes", "channels.txt")


def _read(path):
    family, types = None, {}
    with open(path) as f:
        for line in f:
            line = line.strip()
            if not line or line.startswith("#"):
                continue
            words = line.split()
            if len(words) == 2 and words[0] == "family":
                family = words[1]
            elif len(words) == 2 and family and words[0].startswith(family):
                types[words[0]] = words[1]
            else:
                raise ValueError(f"{path}: cannot read {line!r} (want NAME TYPE, NAME starting with the family)")
    return family, types


FAMILY, TYPES = _read(SOURCE)   # "HDRAC_"; channel name (without prefix) -> name of the generated type

# STATE = "HDRAC_STATE", COMMAND, STATUS, TARGET, CONFIG, TIMING, PLANT_STATUS: the name without the family
globals().update({name[len(FAMILY):]: name for name in TYPES})


def pattern(prefix=""):
    """The LCM regex of every hdrac channel under `prefix`."""
    return re.escape(prefix) + FAMILY + ".*"
