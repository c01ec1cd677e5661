"""Grow-When-Required networks for the first paper's architecture (work in progress).

Done: the vectorised :class:`GWR` (Algorithm 1's growth, habituation, edge ageing and removal)
and :class:`AssociativeGWR` (GWR_a: weighted distance, object-mismatch insertion, temporal
Hebbian links, label links with their normalisation, recognition and chain prediction).
Not yet: the GWR_p / GWR_m / GWR_o hierarchy with delay embedding, the ``gwr`` predictor in the
registry, motion generation and its CLI -- see the README's status table.
"""

from hoi_assist_env.predictors.gwr.associative import AssociativeGWR
from hoi_assist_env.predictors.gwr.network import GWR, GWRParams

__all__ = ["GWR", "AssociativeGWR", "GWRParams"]
