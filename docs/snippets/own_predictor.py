"""Write your own predictor: a need forecast from a constant hazard, scored offline."""

import numpy as np

from hoi_assist_env.data.record import record_episode
from hoi_assist_env.evaluation.anticipation import run_forecasts, score_forecasts
from hoi_assist_env.predictors import NEED_HORIZONS_S, BasePredictor, Prediction, make_predictor, register
from hoi_assist_env.vocabulary import FETCHABLE_OBJECTS


@register
class ConstantHazard(BasePredictor):
    """Every fetchable object is needed at a constant rate: P(needed within h s) = 1 - exp(-h / 120)."""

    name = "constant_hazard"
    forecasts_needs = True

    def _observe(self, frame):
        within = 1.0 - np.exp(-np.asarray(NEED_HORIZONS_S) / 120.0)
        need_probs = np.tile(within, (len(FETCHABLE_OBJECTS), 1)).astype(np.float32)
        return Prediction(current=-1, next=-1, confidence=0.0, need_probs=need_probs)


predictor = make_predictor("constant_hazard")
episode = record_episode(subject=1, index=0, seed=0, scenario="v1", n_activities=4)
scores = score_forecasts([run_forecasts(predictor, episode)], lead_s=30.0, threshold=0.5)
print("need AP at 30 s:", scores["mean_over_objects"]["30s"]["ap"])
