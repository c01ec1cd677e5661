"""The policies that are not a predictor, by name: ``benchmark assist --policy NAME``.

``fetch_all`` (blind, :class:`~hoi_assist_env.envs.policy.FetchAllPolicy`) and ``ppo`` (a trained
agent, :class:`~hoi_assist_env.envs.ppo_policy.PPOPolicy`: it needs ``--checkpoint``).
"""

from __future__ import annotations

from hoi_assist_env.envs.policy import FetchAllPolicy
from hoi_assist_env.envs.ppo_policy import PPOPolicy

POLICIES: dict[str, type] = {"fetch_all": FetchAllPolicy, "ppo": PPOPolicy}


def needs_checkpoint(name: str) -> bool:
    """Whether policy ``name`` is built from a checkpoint (a trained agent)."""
    return bool(getattr(POLICIES[name], "needs_checkpoint", False))
