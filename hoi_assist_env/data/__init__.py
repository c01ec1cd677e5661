"""Datasets: recording episodes, the on-disk format, leave-one-subject-out splits.

Reading datasets (``Episode``, ``load_dataset``, the splits) needs no simulator; recording them
(``generate_dataset``, ``record_episode``, ``check_dataset_request``) loads MuJoCo on first use.
"""

import importlib

from hoi_assist_env.data.episode import Episode, segments
from hoi_assist_env.data.splits import Fold, leave_one_subject_out
from hoi_assist_env.data.storage import Dataset, DatasetError, load_dataset

_NEEDS_MUJOCO = {
    "check_dataset_request": "hoi_assist_env.data.generate",
    "generate_dataset": "hoi_assist_env.data.generate",
    "record_episode": "hoi_assist_env.data.record",
}

__all__ = [
    "Dataset",
    "DatasetError",
    "Episode",
    "Fold",
    "check_dataset_request",
    "generate_dataset",
    "leave_one_subject_out",
    "load_dataset",
    "record_episode",
    "segments",
]


def __getattr__(name: str):
    if name in _NEEDS_MUJOCO:
        return getattr(importlib.import_module(_NEEDS_MUJOCO[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
