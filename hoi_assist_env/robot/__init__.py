"""The mobile YuMi's controller: behaviour tree, whole-body IK with mink, navigation, grasping.

``FetchDeliverController`` (``controller.py``) is the public entry point and ``status.py`` what
it reports; ``servo`` and ``tour`` hold the servo command helpers and the demo's scripted tour.
"""

from hoi_assist_env.robot.controller import FetchDeliverController
from hoi_assist_env.robot.status import ControllerStatus, FetchEvent, RequestResult

__all__ = ["ControllerStatus", "FetchDeliverController", "FetchEvent", "RequestResult"]
