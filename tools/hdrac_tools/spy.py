"""tools/hdrac spy: the lcm wheel's lcm-spy with the project's generated Java types on its classpath."""
import os

from .paths import ToolError, lcm_bin, types_jar


def spy_command(extra_args):
    jar = types_jar()
    if not os.path.isfile(jar):
        raise ToolError(f"{jar} is not built (make build, or ninja -C <build> hdrac_lcmtypes_jar)")
    spy = lcm_bin("lcm-spy")
    if not os.access(spy, os.X_OK):
        raise ToolError(f"{spy} not found: the lcm wheel in the venv is incomplete")
    env = dict(os.environ)
    env["CLASSPATH"] = jar + (os.pathsep + env["CLASSPATH"] if env.get("CLASSPATH") else "")
    return [spy] + list(extra_args), env


def main(extra_args):
    argv, env = spy_command(extra_args)
    os.execve(argv[0], argv, env)
