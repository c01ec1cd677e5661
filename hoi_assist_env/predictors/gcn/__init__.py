"""The second paper's 2G-GCN next-segment predictor (predictor name ``gcn``).

``features.py`` (geometric node features from the observer camera), ``model.py`` (Eqs. 1-5:
node embedding, learned adjacency, graph convolution, GRU, action and object branches),
``targets.py`` (current tuples and the one-segment label shift), ``predictor.py`` (training,
online and offline read-out, safetensors checkpoints).
"""

from hoi_assist_env.predictors.gcn.model import GeometricGCN
from hoi_assist_env.predictors.gcn.predictor import GCNPredictor

__all__ = ["GCNPredictor", "GeometricGCN"]
