"""From the ``gcn`` networks' outputs to :class:`Prediction`s: softmax distributions, the causal
moving average and the tuple read-out (see ``predictor.py``'s module docstring)."""

from __future__ import annotations

import math

import numpy as np
import torch

from hoi_assist_env.predictors.base import NO_PREDICTION, Prediction
from hoi_assist_env.predictors.gcn.model import HEADS
from hoi_assist_env.predictors.gcn.targets import ACTION_OF_LABEL, OBJECT_OF_LABEL


def distributions(outputs: dict[str, torch.Tensor]) -> dict[str, np.ndarray]:
    """(T, classes) softmax distributions of the first sequence of a batch, as float64, and
    ``"needs"``: (T, K, J) the need head's sigmoids."""
    out = {h: torch.softmax(outputs[h][0].double(), dim=-1).cpu().numpy() for h in HEADS}
    out["needs"] = torch.sigmoid(outputs["needs"][0].double()).cpu().numpy()
    return out


def smooth(probs: dict[str, np.ndarray], ema: dict[str, np.ndarray], alpha: float) -> dict[str, np.ndarray]:
    """The causal exponential moving average ``s_t = (1 - alpha) s_(t-1) + alpha p_t`` of each
    (T, ...) distribution, continuing from ``ema`` (head -> last smoothed value, updated in place);
    ``alpha`` 1: no smoothing."""
    if alpha >= 1.0:
        ema.update({h: p[-1] for h, p in probs.items()})
        return probs
    out = {}
    for head, p in probs.items():
        smoothed = np.empty_like(p)
        state = ema.get(head)
        for t in range(p.shape[0]):
            state = p[t] if state is None else (1.0 - alpha) * state + alpha * p[t]
            smoothed[t] = state
        ema[head] = state
        out[head] = smoothed
    return out


def decode(probs: dict[str, np.ndarray], horizon: np.ndarray, label_mask: np.ndarray) -> list[Prediction]:
    """Tuples from (T, classes) distributions of the four heads and (T,) log1p horizons, over the
    labels in ``label_mask`` (L,) bool; each prediction's need forecast from ``probs["needs"]``
    (T, K, J). ``current`` is the best tuple ``p(a) p(o)``, ``next`` the best other one, its share
    of the remaining mass the confidence."""
    needs = probs["needs"].astype(np.float32)
    mask = label_mask.astype(np.float64)
    current_scores = probs["current_action"][:, ACTION_OF_LABEL] * probs["current_object"][:, OBJECT_OF_LABEL]
    current = np.argmax(current_scores * mask, axis=1)
    next_scores = probs["next_action"][:, ACTION_OF_LABEL] * probs["next_object"][:, OBJECT_OF_LABEL] * mask
    next_scores[np.arange(len(current)), current] = 0.0
    nxt = np.argmax(next_scores, axis=1)
    totals = next_scores.sum(axis=1)
    chosen = next_scores[np.arange(len(nxt)), nxt]
    seconds = np.maximum(np.expm1(horizon), 0.0)
    out = []
    for t in range(len(current)):
        if totals[t] <= 0:
            out.append(Prediction(int(current[t]), NO_PREDICTION, 0.0, math.inf, needs[t]))
        else:
            confidence = float(chosen[t] / totals[t])
            out.append(Prediction(int(current[t]), int(nxt[t]), confidence, float(seconds[t]), needs[t]))
    return out
