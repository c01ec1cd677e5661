"""Scores: segmental F1@k and edit, frame-wise classification, anticipation lead time, need targets."""

from hoi_assist_env.metrics.anticipation import (
    LeadTimeSummary,
    false_commit_rate,
    lead_times,
    next_segment_labels,
    summarise_lead_times,
)
from hoi_assist_env.metrics.needs import first_need_times, need_targets
from hoi_assist_env.metrics.segmental import (
    confusion_matrix,
    edit_score,
    f1_at_k,
    frame_accuracy,
    per_class_scores,
    segments_of,
)

__all__ = [
    "LeadTimeSummary",
    "confusion_matrix",
    "edit_score",
    "f1_at_k",
    "false_commit_rate",
    "first_need_times",
    "frame_accuracy",
    "lead_times",
    "need_targets",
    "next_segment_labels",
    "per_class_scores",
    "segments_of",
    "summarise_lead_times",
]
