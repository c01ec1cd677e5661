"""Predictors: the interface, the registry, checkpoints and the baselines.

Predictors see only :class:`~hoi_assist_env.perception.frame.Frame` s (without truth) and
recorded episodes; they never touch MuJoCo.
"""

from hoi_assist_env.predictors.base import (
    DEFAULT_LEAD_S,
    NEED_HORIZONS_S,
    NO_PREDICTION,
    BasePredictor,
    Prediction,
    Predictor,
    PrivilegedPredictor,
    check_need_probs,
)
from hoi_assist_env.predictors.baselines import (
    OraclePredictor,
    PriorPredictor,
    RandomPredictor,
    ReactivePredictor,
)
from hoi_assist_env.predictors.checkpoint import CheckpointError
from hoi_assist_env.predictors.gwr.predictor import GWRPredictor
from hoi_assist_env.predictors.markov import MarkovPredictor
from hoi_assist_env.predictors.registry import (
    available_predictors,
    make_predictor,
    predictor_class,
    register,
    register_lazy,
)

for _cls in (
    OraclePredictor,
    ReactivePredictor,
    MarkovPredictor,
    RandomPredictor,
    PriorPredictor,
    GWRPredictor,
):
    register(_cls)
# PyTorch is imported only when the gcn predictor is made or GCNPredictor is looked up
register_lazy("gcn", "hoi_assist_env.predictors.gcn.predictor:GCNPredictor")


def __getattr__(name: str):
    if name == "GCNPredictor":
        return predictor_class("gcn")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "DEFAULT_LEAD_S",
    "NEED_HORIZONS_S",
    "NO_PREDICTION",
    "BasePredictor",
    "CheckpointError",
    "GCNPredictor",
    "GWRPredictor",
    "MarkovPredictor",
    "OraclePredictor",
    "PriorPredictor",
    "Prediction",
    "Predictor",
    "PrivilegedPredictor",
    "RandomPredictor",
    "ReactivePredictor",
    "available_predictors",
    "check_need_probs",
    "make_predictor",
    "predictor_class",
    "register",
    "register_lazy",
]
