"""A simple frame-wise recogniser: softmax regression on standardised features, smoothed in time.

Trained by full-batch gradient descent (Adam, L2 weight decay, fixed iterations, seeded
initialisation at zero -- so deterministic). Online, the class probabilities are averaged with
an exponential moving average (``smoothing``), and the recognised label is their argmax. It is
what the ``reactive`` and ``markov`` baselines use to know what is happening now.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from hoi_assist_env.data.episode import Episode
from hoi_assist_env.predictors.features import N_FEATURES, FeatureExtractor, episode_features
from hoi_assist_env.vocabulary import LABELS

N_LABELS = len(LABELS)


class SoftmaxRecogniser:
    """Frame-wise label classifier.

    Args:
        iterations: gradient steps.
        learning_rate: Adam step size.
        weight_decay: L2 penalty on the weights.
        smoothing: EMA weight of the newest frame's probabilities, in (0, 1].
    """

    def __init__(
        self,
        iterations: int = 300,
        learning_rate: float = 0.05,
        weight_decay: float = 1e-4,
        smoothing: float = 0.1,
    ) -> None:
        if not 0.0 < smoothing <= 1.0:
            raise ValueError(f"smoothing must be in (0, 1], got {smoothing}")
        self.iterations, self.learning_rate, self.weight_decay, self.smoothing = (
            iterations,
            learning_rate,
            weight_decay,
            smoothing,
        )
        self.mean = np.zeros(N_FEATURES)
        self.scale = np.ones(N_FEATURES)
        self.weights = np.zeros((N_FEATURES, N_LABELS))
        self.bias = np.zeros(N_LABELS)
        self.fitted = False
        self._extract = FeatureExtractor()
        self._probs: np.ndarray | None = None

    def fit(self, episodes: Sequence[Episode]) -> None:
        x = np.concatenate([episode_features(e) for e in episodes])
        y = np.concatenate([e.labels.astype(np.int64) for e in episodes])
        self.mean = x.mean(axis=0)
        self.scale = np.where(x.std(axis=0) > 1e-8, x.std(axis=0), 1.0)
        z = (x - self.mean) / self.scale
        onehot = np.zeros((y.size, N_LABELS))
        onehot[np.arange(y.size), y] = 1.0
        w, b = np.zeros((N_FEATURES, N_LABELS)), np.zeros(N_LABELS)
        m = [np.zeros_like(w), np.zeros_like(b)]
        v = [np.zeros_like(w), np.zeros_like(b)]
        beta1, beta2, eps = 0.9, 0.999, 1e-8
        for step in range(1, self.iterations + 1):
            logits = z @ w + b
            logits -= logits.max(axis=1, keepdims=True)
            p = np.exp(logits)
            p /= p.sum(axis=1, keepdims=True)
            grad = (p - onehot) / y.size
            grads = [z.T @ grad + self.weight_decay * w, grad.sum(axis=0)]
            for i, (param, g) in enumerate(zip((w, b), grads)):
                m[i] = beta1 * m[i] + (1 - beta1) * g
                v[i] = beta2 * v[i] + (1 - beta2) * g * g
                param -= (
                    self.learning_rate
                    * (m[i] / (1 - beta1**step))
                    / (np.sqrt(v[i] / (1 - beta2**step)) + eps)
                )
        self.weights, self.bias, self.fitted = w, b, True

    def reset(self) -> None:
        self._extract.reset()
        self._probs = None

    def probabilities(self, frame) -> np.ndarray:
        """Smoothed (N_LABELS,) class probabilities after ``frame``."""
        if not self.fitted:
            raise RuntimeError("the recogniser is not trained: call fit() or load a checkpoint first")
        z = (self._extract(frame) - self.mean) / self.scale
        logits = z @ self.weights + self.bias
        p = np.exp(logits - logits.max())
        p /= p.sum()
        self._probs = p if self._probs is None else (1 - self.smoothing) * self._probs + self.smoothing * p
        return self._probs

    def state(self, prefix: str = "recogniser_") -> dict[str, np.ndarray]:
        return {f"{prefix}{k}": getattr(self, k) for k in ("mean", "scale", "weights", "bias")}

    def restore(self, arrays: dict[str, np.ndarray], prefix: str = "recogniser_") -> None:
        """Take back :meth:`state`'s arrays; ValueError naming the first that has the wrong
        shape or a non-finite value (nothing is changed then)."""
        shapes = {
            "mean": (N_FEATURES,),
            "scale": (N_FEATURES,),
            "weights": (N_FEATURES, N_LABELS),
            "bias": (N_LABELS,),
        }
        values = {}
        for k, shape in shapes.items():
            a = np.asarray(arrays[f"{prefix}{k}"], dtype=np.float64)
            if a.shape != shape or not np.isfinite(a).all():
                raise ValueError(
                    f"recogniser array {prefix}{k} must be {shape} and finite, got {a.shape}"
                    + ("" if a.shape != shape else " with NaN or infinite values")
                )
            values[k] = a
        if np.any(values["scale"] <= 0):
            raise ValueError(f"recogniser array {prefix}scale must be positive")
        for k, a in values.items():
            setattr(self, k, a)
        self.fitted = True
