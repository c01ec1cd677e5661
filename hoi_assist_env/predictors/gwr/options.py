"""The ``gwr`` predictor's options: their valid choices, their checks and the JSON-ready record.

:class:`~hoi_assist_env.predictors.gwr.predictor.GWRPredictor` takes every option as a
constructor argument (so ``make_predictor`` and ``--config`` list them; the defaults are the
first paper's Table I where it gives them); :func:`checked_options` turns those arguments into
the record the predictor, its networks and its checkpoints read (``GWRPredictor.options``), or
raises a ``ValueError`` naming the first option out of its range.
"""

from __future__ import annotations

#: The next-segment read-outs (:mod:`~hoi_assist_env.predictors.gwr.readouts`).
READOUTS = ("strongest", "beam", "next_links")
#: What the need forecast reads at each step of GWR_a's chain (:mod:`~hoi_assist_env.predictors.gwr.needs`).
NEED_READOUTS = ("labels", "next_links")
#: The :class:`GWRParams` options the four networks share (each its own edge age and size).
SHARED_GWR_PARAMS = ("activation_threshold", "firing_threshold", "eps_b", "eps_n", "tau_b", "tau_n", "kappa")
#: Options kept as whole numbers, and as real numbers, in the record.
INTEGERS = ("epochs", "window", "lag", "stride", "max_chain", "next_window", "link_epochs")
REALS = ("input_scale", "smoothing", "object_weight")


def checked_options(arguments: dict) -> dict:
    """The option record of ``GWRPredictor``'s constructor ``arguments`` (name -> value, every
    option but ``commit_threshold``), checked: the whole-number options as ``int``, the scales as
    ``float``, the per-network tuples as lists, the rest as given."""
    o = dict(arguments)
    if o["window"] < o["lag"] or o["lag"] < 1:
        raise ValueError(f"need window >= lag >= 1, got window={o['window']}, lag={o['lag']}")
    if o["readout"] not in READOUTS:
        raise ValueError(f"readout must be one of {list(READOUTS)}, got {o['readout']!r}")
    if o["need_readout"] not in NEED_READOUTS:
        raise ValueError(f"need_readout must be one of {list(NEED_READOUTS)}, got {o['need_readout']!r}")
    if o["epochs"] < 1 or o["stride"] < 1:
        raise ValueError(f"epochs and stride must be >= 1, got epochs={o['epochs']}, stride={o['stride']}")
    if not 0 <= o["link_epochs"] <= o["epochs"]:
        raise ValueError(f"link_epochs must be in [0, epochs={o['epochs']}], got {o['link_epochs']}")
    if o["horizon_s"] <= 0:
        raise ValueError(f"horizon_s must be > 0, got {o['horizon_s']}")
    if o["object_weight"] <= 0:
        raise ValueError(f"object_weight must be > 0, got {o['object_weight']}")
    if not 0.0 < o["smoothing"] <= 1.0:
        raise ValueError(f"smoothing must be in (0, 1], got {o['smoothing']}")
    return {
        **o,
        **{k: int(o[k]) for k in INTEGERS},
        **{k: float(o[k]) for k in REALS},
        "max_edge_age": list(o["max_edge_age"]),
        "max_neurons": list(o["max_neurons"]),
    }
