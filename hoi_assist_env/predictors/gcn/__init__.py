"""The second paper's 2G-GCN next-segment predictor (predictor name ``gcn``).

``features.py`` (geometric node features from the observer camera), ``model.py`` (Eqs. 1-5:
node embedding, learned adjacency, graph convolution, GRU, action and object branches),
``targets.py`` (current tuples and the one-segment label shift), ``predictor.py`` (training,
online and offline read-out, safetensors checkpoints). ``model.py`` and ``predictor.py`` need
PyTorch; this package imports them (and so PyTorch) only when one of their names is looked up.
"""

import importlib

_EXPORTS = {"GeometricGCN": "model", "GCNPredictor": "predictor"}

__all__ = ["GCNPredictor", "GeometricGCN"]


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(importlib.import_module(f"{__name__}.{_EXPORTS[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
