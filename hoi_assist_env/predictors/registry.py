"""Make predictors by name: ``make_predictor("markov", commit_threshold=0.6)``."""

from __future__ import annotations

import inspect

from hoi_assist_env.predictors.base import BasePredictor

_REGISTRY: dict[str, type[BasePredictor]] = {}


def register(cls: type[BasePredictor]) -> type[BasePredictor]:
    """Class decorator (or call) adding ``cls`` under ``cls.name``."""
    if cls.name in _REGISTRY and _REGISTRY[cls.name] is not cls:
        raise ValueError(f"a predictor named {cls.name!r} is already registered")
    _REGISTRY[cls.name] = cls
    return cls


def available_predictors() -> list[str]:
    """Names accepted by :func:`make_predictor`, sorted."""
    return sorted(_REGISTRY)


def make_predictor(name: str, **config) -> BasePredictor:
    """A new predictor ``name`` configured with ``config``; clear errors for bad names/options."""
    if name not in _REGISTRY:
        raise ValueError(f"unknown predictor {name!r}; available predictors: {available_predictors()}")
    cls = _REGISTRY[name]
    params = [p for p in inspect.signature(cls.__init__).parameters if p != "self"]
    unknown = sorted(set(config) - set(params))
    if unknown:
        raise ValueError(f"unknown option(s) {unknown} for predictor {name!r}; valid options: {params}")
    return cls(**config)
