"""tools/hdrac view --live: the frames its composer makes of the newest messages (no bus, no browser): the
set-point x_d of a run that follows a trajectory (and in the pose task its frame R_d), and none for a step
target."""
import json
import os
import sys
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, os.path.join(os.environ["HDRAC_BUILD_DIR"], "lcmtypes"))
sys.path.insert(0, os.path.join(REPO, "tools"))

import hdrac as T  # noqa: E402
from hdrac_tools import channels as CH  # noqa: E402
from hdrac_tools import viewlive  # noqa: E402
from hdrac_tools.paths import import_types  # noqa: E402

PUMA = os.path.join(REPO, "robot", "puma560.urdf")


class Outbox:
    def __init__(self):
        self.sent = []

    def publish(self, kind, data):
        self.sent.append((kind, json.loads(data)))


def state(k):
    s = T.joint_state_t()
    s.utime, s.seq, s.num_joints, s.flags = 1000 * k, k, 6, 0
    s.position = [0.1 * k, -0.5, 0.3, 0.0, 0.4, 0.0]
    s.velocity = [0.0] * 6
    s.torque_applied = [0.0] * 6
    return s.encode()


def status(k, xd, vd, task="position", qd=(1.0, 0.0, 0.0, 0.0)):
    st = T.controller_status_t()
    st.utime, st.state_seq = 1000 * k, k
    st.scheme, st.variant, st.damping, st.task = "hdrac", "dddlsm", "rho2", task
    st.target_position = [0.4, 0.1, 0.5]
    st.target_orientation = [1.0, 0.0, 0.0, 0.0]
    st.desired_position, st.desired_velocity = list(xd), list(vd)
    st.desired_orientation = list(qd)
    st.torque_command = [0.0] * 6
    return st.encode()


def config(trajectory):
    c = T.config_t()
    c.utime, c.source = 0, "controller"
    c.text = json.dumps({"name": "t", "robot": PUMA, "trajectory": {"kind": trajectory},
                         "controller": {"task": "position"}})
    return c.encode()


class Frames(unittest.TestCase):
    def compose(self, raws):
        out = Outbox()
        comp = viewlive.Composer(None, out, import_types(), None, 60.0)
        for raw in raws:
            comp.compose(raw)
        return [f for kind, f in out.sent if kind == "frame"]

    def test_a_step_target_has_no_setpoint(self):
        frames = self.compose([{CH.CONFIG: config("none"), CH.STATE: state(k),
                                CH.STATUS: status(k, [0.4, 0.1, 0.5], [0.0] * 3)} for k in range(3)])
        self.assertEqual(len(frames), 3)
        self.assertEqual([f["desired"] for f in frames], [None] * 3)
        self.assertEqual(frames[-1]["target"], [0.4, 0.1, 0.5])

    def test_a_trajectory_sends_its_setpoint(self):
        # configured: from the first frame, also while x_d rests on the target
        xd = [[0.4, 0.1, 0.5], [0.41, 0.1, 0.5], [0.42, 0.11, 0.5]]
        frames = self.compose([{CH.CONFIG: config("line"), CH.STATE: state(k),
                                CH.STATUS: status(k, xd[k], [0.0] * 3)} for k in range(3)])
        self.assertEqual([f["desired"] for f in frames], xd)
        self.assertEqual([f["desired_orientation"] for f in frames], [None] * 3)  # position task: no R_d

    def test_a_pose_trajectory_sends_its_setpoint_frame(self):
        xd = [[0.4, 0.1, 0.5], [0.41, 0.1, 0.5], [0.42, 0.11, 0.5]]
        qd = [[1.0, 0.0, 0.0, 0.0], [0.9998, 0.02, 0.0, 0.0], [0.9992, 0.04, 0.0, 0.0]]
        frames = self.compose([{CH.CONFIG: config("waypoints"), CH.STATE: state(k),
                                CH.STATUS: status(k, xd[k], [0.0] * 3, "pose", qd[k])} for k in range(3)])
        self.assertEqual([f["desired"] for f in frames], xd)
        self.assertEqual([f["desired_orientation"] for f in frames], qd)
        # a step target in the pose task: neither
        frames = self.compose([{CH.CONFIG: config("none"), CH.STATE: state(k),
                                CH.STATUS: status(k, xd[0], [0.0] * 3, "pose", qd[1])} for k in range(3)])
        self.assertEqual([(f["desired"], f["desired_orientation"]) for f in frames], [(None, None)] * 3)

    def test_a_moving_setpoint_without_configuration(self):
        xd = [[0.4, 0.1, 0.5], [0.41, 0.1, 0.5], [0.42, 0.1, 0.5]]
        vd = [[0.0] * 3, [0.01, 0.0, 0.0], [0.0] * 3]
        raws = [{CH.CONFIG: config("none"), CH.STATE: state(k), CH.STATUS: status(k, xd[k], vd[k])}
                for k in range(3)]
        frames = self.compose(raws)
        # none until x_d moves, then every frame of the run
        self.assertEqual([f["desired"] for f in frames], [None, xd[1], xd[2]])


if __name__ == "__main__":
    sys.path.insert(0, os.path.join(os.path.dirname(HERE), "support"))
    import unittest_main
    unittest_main.main()
