"""Where things are: the repository, the build tree, the venv, the lcm wheel's programs."""
import os
import sys

REPO_ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


class ToolError(Exception):
    """An error the command line reports as one line and a non-zero exit code."""

    def __init__(self, message, code=2):
        super().__init__(message)
        self.code = code


def build_dir():
    return os.path.abspath(os.environ.get("HDRAC_BUILD_DIR") or os.path.join(REPO_ROOT, "build"))


def build_program(name):
    return os.path.join(build_dir(), "bin", name)


def lcm_site():
    """The venv's site-packages, where the lcm wheel keeps bin/, lib/ and share/java/."""
    import lcm
    return os.path.dirname(os.path.dirname(os.path.abspath(lcm.__file__)))


def lcm_bin(name):
    return os.path.join(lcm_site(), "bin", name)


def types_jar():
    return os.path.join(build_dir(), "share", "java", "hdrac-lcmtypes.jar")


def import_types():
    """Puts <build>/lcmtypes on sys.path and returns the generated hdrac module."""
    d = os.path.join(build_dir(), "lcmtypes")
    if not os.path.isfile(os.path.join(d, "hdrac", "joint_state_t.py")):
        raise ToolError(f"the generated Python types are not in {d}/hdrac: build first (make build, or "
                        f"ninja -C {build_dir()} hdrac_lcmtypes_py), or set HDRAC_BUILD_DIR")
    if d not in sys.path:
        sys.path.insert(0, d)
    import hdrac
    return hdrac
