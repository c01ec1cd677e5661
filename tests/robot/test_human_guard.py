"""The safety yield on its own: measurements in, yield / resume and the IK's clearance out."""

import numpy as np
import pytest

from hoi_assist_env.robot.human_guard import (
    CLEAR_STEPS,
    CLEARANCE_SLACK_M,
    FINGER_MARGIN_S,
    MOVING_HUMAN_MARGIN_M,
    STILL_STEPS,
    YIELD_APPROACH_MPS,
    HumanGuard,
)


class _IK:
    def __init__(self):
        self.clearance, self.finger_margin = None, None

    def set_clearance(self, clearance_m):
        self.clearance = clearance_m


class _Watch:
    """Measurements as HumanWatch gives them, set by the test."""

    def __init__(self):
        self.clearance, self.normal, self.min_clearance = 1.0, np.array([0.0, 1.0, 0.0]), 1.0
        self.speed_near, self.approach_speed = 0.0, 0.0

    def measure(self, limit):
        self.min_clearance = min(self.min_clearance, self.clearance)


def _guard():
    ik, watch = _IK(), _Watch()
    return HumanGuard(ik, watch, clearance_m=0.15, guard_m=0.10), ik, watch


def test_a_human_moving_close_makes_the_robot_yield_and_leaving_resumes_it():
    guard, _, watch = _guard()
    watch.clearance, watch.approach_speed = 0.20, 2 * YIELD_APPROACH_MPS
    change = guard.update(0.0)  # with or without a fetch running
    assert change[0] == "yield" and "0.200 m" in change[1] and guard.yielding and guard.yield_count == 1
    watch.clearance, watch.approach_speed = guard.band + 0.05, 0.0
    for k in range(CLEAR_STEPS - 1):
        assert guard.update(k * 0.033) is None
    assert guard.update(1.0)[0] == "resumed" and not guard.yielding
    assert guard.min_clearance == pytest.approx(0.20)


def test_a_still_human_inside_the_band_is_no_reason_to_yield_but_inside_the_clearance_is():
    guard, _, watch = _guard()
    watch.clearance, watch.approach_speed = 0.20, 0.1 * YIELD_APPROACH_MPS
    assert guard.update(0.0) is None  # the IK's clearance bounds the approach
    # the IK meets its clearance to within millimetres: the robot's own approach ending just
    # inside it is no intrusion (yielding there livelocked a delivery)
    watch.clearance = 0.15 - 0.5 * CLEARANCE_SLACK_M
    assert guard.update(0.0) is None and not guard.yielding
    watch.clearance = 0.15 - 1.5 * CLEARANCE_SLACK_M
    change = guard.update(0.0)
    assert change[0] == "yield" and "inside the clearance" in change[1]
    # standing still 1 cm beyond the clearance for STILL_STEPS steps ends it
    watch.clearance = 0.161
    for _ in range(STILL_STEPS - 1):
        assert guard.update(0.0) is None
    assert guard.update(0.0)[0] == "resumed"


def test_a_moving_human_nearby_widens_the_ik_clearance_and_arms_the_finger_margin():
    guard, ik, watch = _guard()
    guard.update(0.0)
    assert ik.clearance == pytest.approx(0.15) and ik.finger_margin is False
    watch.speed_near = 1.0
    guard.update(10.0)
    assert ik.clearance == pytest.approx(0.15 + MOVING_HUMAN_MARGIN_M) and ik.finger_margin
    watch.speed_near = 0.0
    guard.update(10.0 + FINGER_MARGIN_S - 0.1)
    assert ik.clearance == pytest.approx(0.15) and ik.finger_margin
    guard.update(10.0 + FINGER_MARGIN_S + 0.1)
    assert not ik.finger_margin


def test_arm_speed_falls_to_half_at_the_clearance():
    guard, _, watch = _guard()
    for dist, scale in ((1.0, 1.0), (0.25, 1.0), (0.20, 0.75), (0.15, 0.5), (0.0, 0.5)):
        watch.clearance = dist
        guard.update(0.0)
        assert guard.margin_scale() == pytest.approx(scale)
