"""The policies that are not a predictor, by name: ``benchmark assist --policy NAME``.

``fetch_all`` (blind, :class:`~hoi_assist_env.envs.policy.FetchAllPolicy`) and ``ppo`` (a trained
agent, :class:`~hoi_assist_env.envs.ppo_policy.PPOPolicy`: it needs ``--checkpoint``). A policy
that plays a checkpoint may also run under a labelled row name ``BASE-LABEL`` (e.g.
``ppo-markov``), so that several trained agents are rows of one run, each with its own
checkpoint: ``--policy ppo --policy ppo-markov --checkpoint ppo=DIR --checkpoint ppo-markov=DIR2``.
"""

from __future__ import annotations

from hoi_assist_env.envs.policy import FetchAllPolicy
from hoi_assist_env.envs.ppo_policy import PPOPolicy
from hoi_assist_env.predictors.registry import labelled_base

POLICIES: dict[str, type] = {"fetch_all": FetchAllPolicy, "ppo": PPOPolicy}


def policy_class(row: str) -> type | None:
    """The policy class a row name plays: a name of :data:`POLICIES`, or ``BASE-LABEL`` for a
    ``BASE`` that needs a checkpoint; ``None`` when the name is neither."""
    if row in POLICIES:
        return POLICIES[row]
    base = labelled_base(row)
    if base in POLICIES and _needs(POLICIES[base]):
        return POLICIES[base]
    return None


def is_policy(row: str) -> bool:
    """Whether row name ``row`` plays a policy (rather than a predictor)."""
    return policy_class(row) is not None


def needs_checkpoint(row: str) -> bool:
    """Whether the policy of row name ``row`` is built from a checkpoint (a trained agent)."""
    cls = policy_class(row)
    if cls is None:
        raise KeyError(f"{row!r} names no policy; available policies: {sorted(POLICIES)}")
    return _needs(cls)


def _needs(cls: type) -> bool:
    return bool(getattr(cls, "needs_checkpoint", False))
