"""The sweep's oracle on robot/ur5.urdf, whose joints 1, 2, 4, 5 and 6 have limits of +-2 pi: a joint with
finite limits is limited whatever their width (the controller's position bound and the plant's stops keep
it), so at 2 pi a gradient pushing it outward is dropped from the projected gradient and a final q beyond
2 pi is a limit violation; a continuous joint (the same URDF with joint 1 made continuous) is not limited.
The sampling box of a +-2 pi joint stays [-pi, pi] (the seeds give the same starts)."""
import math
import os
import re
import sys
import tempfile
import unittest

import numpy as np

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(REPO, "tools"))
from hdrac_tools import sweep as S  # noqa: E402

UR5 = os.path.join(REPO, "robot", "ur5.urdf")
TWO_PI = 6.28318530718  # the URDF's value


def arm_at_limit(arm):
    """A q with joint 1 held where the position bound holds it (1 mrad inside 2 pi) and a target whose pull
    drives joint 1 outward: the tool pose of q with joint 1 turned 0.3 rad further."""
    q = np.array([TWO_PI - 1e-3, -1.2, 1.1, -0.8, 1.4, 0.3])
    q_t = q.copy()
    q_t[0] += 0.3
    p_t, R_t = arm.model.pose(q_t)
    return q, p_t, R_t


class Oracle(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.arm = S.Arm("robot-ur5", UR5, "tool")
        with open(UR5) as f:
            text = f.read()
        name = re.findall(r'<joint name="([^"]+)" type="revolute"', text)[0]
        cls.tmp = tempfile.TemporaryDirectory()
        path = os.path.join(cls.tmp.name, "ur5_continuous.urdf")
        with open(path, "w") as f:
            f.write(text.replace(f'<joint name="{name}" type="revolute"', f'<joint name="{name}" type="continuous"'))
        cls.continuous = S.Arm("ur5_continuous", path, "tool")

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def test_two_pi_joints_are_limited(self):
        np.testing.assert_array_equal(self.arm.limited, [True] * 6)
        self.assertAlmostEqual(self.arm.upper[0], TWO_PI, places=12)
        self.assertAlmostEqual(self.arm.lower[2], -math.pi, places=10)

    def test_outward_gradient_at_two_pi_is_dropped(self):
        q, p_t, R_t = arm_at_limit(self.arm)
        _, g = self.arm.value_grad(q, p_t, R_t)
        self.assertLess(g[0], -1e-3)  # V falls as joint 1 goes beyond 2 pi
        pg = self.arm.projected_gradient(q, p_t, R_t)
        self.assertEqual(pg[0], 0.0)
        np.testing.assert_array_equal(pg[1:], g[1:])
        # the same q 10 mrad inside: not at the limit, the component is kept
        q_in = q.copy()
        q_in[0] -= 1e-2
        _, g_in = self.arm.value_grad(q_in, p_t, R_t)
        self.assertEqual(self.arm.projected_gradient(q_in, p_t, R_t)[0], g_in[0])
        self.assertLess(g_in[0], -1e-3)

    def test_continuous_joint_keeps_its_gradient(self):
        self.assertFalse(self.continuous.limited[0])
        np.testing.assert_array_equal(self.continuous.limited[1:], [True] * 5)
        q, p_t, R_t = arm_at_limit(self.continuous)
        _, g = self.continuous.value_grad(q, p_t, R_t)
        self.assertLess(g[0], -1e-3)
        self.assertEqual(self.continuous.projected_gradient(q, p_t, R_t)[0], g[0])

    def test_limit_violation_beyond_two_pi(self):
        q = np.array([TWO_PI + 0.01, 0.0, 0.0, 0.0, 0.0, 0.0])
        self.assertAlmostEqual(S.limit_violation(self.arm, q), 0.01, places=9)
        self.assertEqual(S.limit_violation(self.continuous, q), 0.0)

    def test_sampling_box_unchanged(self):
        for arm in (self.arm, self.continuous):
            np.testing.assert_allclose(arm.sample_lo[[0, 1, 3, 4, 5]], -math.pi)
            np.testing.assert_allclose(arm.sample_hi[[0, 1, 3, 4, 5]], math.pi)
        self.assertAlmostEqual(self.arm.sample_lo[2], -math.pi + S.LIMIT_MARGIN_RAD, places=10)
        rng = np.random.default_rng(3)
        qs = np.array([self.arm.random_q(rng) for _ in range(200)])
        self.assertTrue(np.all(np.abs(qs) <= math.pi))


if __name__ == "__main__":
    unittest.main()
