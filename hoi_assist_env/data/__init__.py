"""Datasets: recording episodes, the on-disk format, leave-one-subject-out splits."""

from hoi_assist_env.data.episode import Episode, segments
from hoi_assist_env.data.generate import generate_dataset
from hoi_assist_env.data.record import record_episode
from hoi_assist_env.data.splits import Fold, leave_one_subject_out
from hoi_assist_env.data.storage import Dataset, DatasetError, load_dataset

__all__ = [
    "Dataset",
    "DatasetError",
    "Episode",
    "Fold",
    "generate_dataset",
    "leave_one_subject_out",
    "load_dataset",
    "record_episode",
    "segments",
]
