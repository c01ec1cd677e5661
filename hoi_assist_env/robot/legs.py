"""Straight base legs near furniture: their clearance with the robot as it stands, and the side
step around furniture beside the last leg of a route.

The occupancy grid grows tall furniture by the tucked arms' reach, but a straight line beside it
can still pass within it; :class:`StraightLegs` sweeps the robot's collision model (the IK's,
:meth:`~hoi_assist_env.robot.ik.WholeBodyIK.furniture_clearance`) along such a line.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from hoi_assist_env.robot.ik import WholeBodyIK
from hoi_assist_env.robot.path_follower import PathFollower

#: Straight lines inside the furniture margin (backing out, the last leg) are checked with the
#: robot as it stands for furniture closer than this (m) that neither end pose is that close to
#: (:meth:`StraightLegs.clear`): tall furniture is grown in the grid by the tucked arms'
#: reach, but a line beside it can still pass within it (the tripod's pole by the table's end).
LEG_CLEARANCE_M = 0.02
#: Sideways offsets (m) tried for the side step, and the spacing (m) of the checked poses and
#: of the waypoints on the slanted leg (the follower steers straight only through waypoints).
SIDE_STEPS_M = tuple(np.round(np.arange(0.05, 0.501, 0.05), 2))
LEG_SAMPLE_M = 0.02
LEG_WAYPOINT_M = 0.10


class StraightLegs:
    """Clearance checks of straight base legs (world frame, metres, yaw in rad).

    Args:
        ik: the whole-body IK whose collision model is swept.
        arm_setpoints: the arms' joint setpoints now, per side (7,) rad (the arms as they stand).
    """

    def __init__(self, ik: WholeBodyIK, arm_setpoints: Callable[[], dict[str, np.ndarray]]) -> None:
        self.ik = ik
        self.arm_setpoints = arm_setpoints

    def clearances(self, start_xy: np.ndarray, goal_xy: np.ndarray, yaw: float) -> np.ndarray:
        """Robot-furniture distances (m, capped at 0.08) at poses every :data:`LEG_SAMPLE_M`
        along the straight line from ``start_xy`` to ``goal_xy`` (world, m) at heading ``yaw``,
        the arms as they stand now (``WholeBodyIK.furniture_clearance``), first to last."""
        start, goal = np.asarray(start_xy, dtype=float)[:2], np.asarray(goal_xy, dtype=float)[:2]
        n = max(2, int(np.ceil(np.linalg.norm(goal - start) / LEG_SAMPLE_M)) + 1)
        xy = np.linspace(start, goal, n)
        ik = self.ik
        ik.sync(self.arm_setpoints())
        return ik.furniture_clearance(np.column_stack([xy, np.full(n, float(yaw))]))

    def clearance(self, start_xy: np.ndarray, goal_xy: np.ndarray, yaw: float) -> float:
        """Smallest of :meth:`clearances` (m)."""
        return float(self.clearances(start_xy, goal_xy, yaw).min())

    def clear(self, start_xy: np.ndarray, goal_xy: np.ndarray, yaw: float) -> bool:
        """Whether the straight line keeps :data:`LEG_CLEARANCE_M` from furniture, or, where an
        end pose is itself nearer (parked at a table), no less than 5 mm under that end's."""
        return self.check(start_xy, goal_xy, yaw)[0]

    def check(self, start_xy: np.ndarray, goal_xy: np.ndarray, yaw: float) -> tuple[bool, float]:
        """(:meth:`clear`, :meth:`clearance`) from one sweep."""
        clear = self.clearances(start_xy, goal_xy, yaw)
        lowest = float(clear.min())
        return lowest >= min(LEG_CLEARANCE_M, min(clear[0], clear[-1]) - 0.005), lowest

    def side_step(
        self, follower: PathFollower, pose: np.ndarray, event: Callable[[str, str], None]
    ) -> PathFollower | None:
        """A follower around furniture beside the straight last leg, or None when it is clear.

        Called once the base stands on the leg at the goal's heading. When the leg from here
        to the goal is not :meth:`clear`, the base (holonomic) first steps sideways by the
        smallest of :data:`SIDE_STEPS_M`, either way, from which the step and the slanted line
        to the goal are both clear, then follows that line (event ``"side_step"``). None of them
        clear: the leg is kept (event ``"side_step"`` saying so).

        Args:
            follower: the follower on its last leg.
            pose: the base pose (x, y, yaw) now.
            event: ``event(kind, detail)`` logs the side step.
        """
        goal = follower.goal
        yaw = float(goal[2])
        ok, direct = self.check(pose[:2], goal[:2], yaw)
        if ok:
            return None
        lateral = np.array([-np.sin(yaw), np.cos(yaw)])
        for step in SIDE_STEPS_M:
            best = None
            for sign in (1.0, -1.0):
                side = pose[:2] + sign * step * lateral
                (ok_step, to_side), (ok_line, to_goal) = (
                    self.check(pose[:2], side, yaw),
                    self.check(side, goal[:2], yaw),
                )
                if ok_step and ok_line and (best is None or min(to_side, to_goal) > best[1]):
                    best = (side, min(to_side, to_goal))
            if best is not None:
                side = best[0]
                length = float(np.linalg.norm(goal[:2] - side))
                n = max(1, int(np.ceil(length / LEG_WAYPOINT_M)))
                line = [side + (goal[:2] - side) * (k / n) for k in range(1, n)]
                where = "left" if np.dot(side - pose[:2], lateral) > 0 else "right"
                event(
                    "side_step",
                    f"the straight leg passes furniture {direct * 1000:.0f} mm away: stepping "
                    f"{step * 100:.0f} cm to the {where} first",
                )
                return PathFollower(
                    [pose[:2], side, *line, goal[:2]],
                    yaw,
                    tolerance_m=follower.tolerance_m,
                    tolerance_rad=follower.tolerance_rad,
                    grid=follower.grid,
                )
        event(
            "side_step",
            f"the straight leg passes furniture {direct * 1000:.0f} mm away; no side step clears it",
        )
        return None
