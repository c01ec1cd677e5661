"""Leave-one-subject-out cross-validation (the first paper's protocol)."""

from __future__ import annotations

from dataclasses import dataclass

from hoi_assist_env.data.episode import Episode


@dataclass(frozen=True)
class Fold:
    """One fold: train on every subject but ``test_subject``, test on that subject."""

    test_subject: int
    train: tuple[Episode, ...]
    test: tuple[Episode, ...]


def leave_one_subject_out(episodes: list[Episode]) -> list[Fold]:
    """One :class:`Fold` per subject present, in subject order.

    Raises ``ValueError`` with fewer than two subjects (no fold would have training data).
    """
    subjects = sorted({e.subject_id for e in episodes})
    if len(subjects) < 2:
        raise ValueError(f"leave-one-subject-out needs at least 2 subjects, got {subjects}")
    return [
        Fold(
            s,
            tuple(e for e in episodes if e.subject_id != s),
            tuple(e for e in episodes if e.subject_id == s),
        )
        for s in subjects
    ]
