"""Grow-When-Required networks for the first paper's architecture.

:class:`GWR` (Algorithm 1's growth, habituation, edge ageing and removal, vectorised),
:class:`AssociativeGWR` (GWR_a: weighted distance, object-mismatch insertion, temporal Hebbian
links, label links with their normalisation, recognition and chain prediction), and the
``gwr`` predictor (``predictor.py``): the GWR_p / GWR_m / GWR_o hierarchy with delay embedding.
"""

from hoi_assist_env.predictors.gwr.associative import AssociativeGWR
from hoi_assist_env.predictors.gwr.network import GWR, GWRParams

__all__ = ["GWR", "AssociativeGWR", "GWRParams"]
