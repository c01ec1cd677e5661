"""Make predictors by name: ``make_predictor("markov", commit_threshold=0.6)``.

A predictor is registered either as its class (:func:`register`) or lazily as the dotted path
of its class (:func:`register_lazy`), imported the first time it is made or looked up. The
``gcn`` predictor is registered lazily so that PyTorch (about 240 MB resident and 2 s to
import) is loaded only by those who use it.
"""

from __future__ import annotations

import importlib
import inspect
import re

from hoi_assist_env.predictors.base import BasePredictor

_REGISTRY: dict[str, type[BasePredictor]] = {}
#: name -> "package.module:ClassName", imported on first use
_LAZY: dict[str, str] = {}
#: A label after ``BASE-`` in a benchmark row's name: letters, digits and underscores.
_LABEL = re.compile(r"[A-Za-z0-9_]+")


def labelled_base(row: str) -> str | None:
    """``BASE`` of a labelled benchmark row name ``BASE-LABEL`` (one predictor or trained agent
    under options or a checkpoint of its own, beside its plain row: ``gwr-next_links``,
    ``ppo-markov``), or None when ``row`` is not one. Whether ``BASE`` exists is the caller's
    question."""
    base, sep, label = row.partition("-")
    return base if sep and base and _LABEL.fullmatch(label) else None


def register(cls: type[BasePredictor]) -> type[BasePredictor]:
    """Class decorator (or call) adding ``cls`` under ``cls.name``."""
    if (cls.name in _REGISTRY and _REGISTRY[cls.name] is not cls) or (
        cls.name in _LAZY and _LAZY[cls.name] != f"{cls.__module__}:{cls.__qualname__}"
    ):
        raise ValueError(f"a predictor named {cls.name!r} is already registered")
    _REGISTRY[cls.name] = cls
    _LAZY.pop(cls.name, None)
    return cls


def register_lazy(name: str, target: str) -> None:
    """Register the class at ``target`` (``"package.module:ClassName"``) under ``name``, unimported."""
    module, sep, attr = target.partition(":")
    if not sep or not module or not attr:
        raise ValueError(f"lazy predictor target must read 'package.module:ClassName', got {target!r}")
    if name in _REGISTRY or (name in _LAZY and _LAZY[name] != target):
        raise ValueError(f"a predictor named {name!r} is already registered")
    _LAZY[name] = target


def predictor_class(name: str) -> type[BasePredictor]:
    """The class registered under ``name`` (importing it if it was registered lazily)."""
    if name in _LAZY:
        module, _, attr = _LAZY[name].partition(":")
        cls = getattr(importlib.import_module(module), attr)
        if cls.name != name:
            raise ValueError(f"{_LAZY[name]} is named {cls.name!r}, registered as {name!r}")
        register(cls)
    if name not in _REGISTRY:
        raise ValueError(f"unknown predictor {name!r}; available predictors: {available_predictors()}")
    return _REGISTRY[name]


def available_predictors() -> list[str]:
    """Names accepted by :func:`make_predictor`, sorted."""
    return sorted({*_REGISTRY, *_LAZY})


def make_predictor(name: str, **config) -> BasePredictor:
    """A new predictor ``name`` configured with ``config``; clear errors for bad names/options."""
    cls = predictor_class(name)
    params = [p for p in inspect.signature(cls.__init__).parameters if p != "self"]
    unknown = sorted(set(config) - set(params))
    if unknown:
        raise ValueError(f"unknown option(s) {unknown} for predictor {name!r}; valid options: {params}")
    return cls(**config)
