"""Subject profiles: a body (anthropometry) plus how the person moves and what they habitually do.

Six default subjects differ in height, limb lengths, handedness, speed, amplitude, timing noise
and habits (the transition probabilities of :mod:`hoi_assist_env.human.grammar`), so that
next-segment prediction is learnable but not trivial, and leave-one-subject-out means something.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from hoi_assist_env.world.anthropometry import DEFAULT_BODIES, BodyProfile


@dataclass(frozen=True)
class Habits:
    """Branch probabilities of a subject's activity grammar.

    Attributes:
        start_weights: relative weight of starting each activity from ``idle``; keys are the
            first segment's object (``"mug"``, ``"phone"``, ``"biscuit_box"``, ``"can"`` for the
            daily set; ``"bottle"``, ``"test_tube"``, ``"laptop"`` for the lab set).
        can_drink: P(drink from the can | picked up the can); otherwise pour into the mug.
        pour_then_mug: P(pick up the mug | poured into it); otherwise pause.
        eat_again: P(take another biscuit | ate one).
        bottle_to_cup: P(pour into the cup | lifted the bottle); otherwise into the tube.
        work_then_solve: P(solve on the notebook | worked on the laptop).
        solve_then_work: P(work on the laptop | solved on the notebook).
    """

    start_weights: dict[str, float]
    can_drink: float
    pour_then_mug: float
    eat_again: float
    bottle_to_cup: float
    work_then_solve: float
    solve_then_work: float

    def __post_init__(self) -> None:
        for name in (
            "can_drink",
            "pour_then_mug",
            "eat_again",
            "bottle_to_cup",
            "work_then_solve",
            "solve_then_work",
        ):
            p = getattr(self, name)
            if not 0.0 <= p <= 1.0:
                raise ValueError(f"Habits.{name} must be a probability in [0, 1], got {p}")
        if any(w < 0 for w in self.start_weights.values()) or sum(self.start_weights.values()) <= 0:
            raise ValueError("Habits.start_weights must be non-negative and not all zero")


@dataclass(frozen=True)
class SubjectProfile:
    """One simulated person.

    Attributes:
        body: anthropometry (height, mass, handedness).
        speed: duration multiplier of every motion phase (< 1 is faster).
        amplitude: scale of the motion's excursions (how high objects are lifted, how far the
            elbow swings out), 1.0 nominal.
        timing_noise: relative standard deviation of each phase duration (log-normal).
        motion_noise_m: standard deviation of each keyframe's hand target, metres.
        pause_s: (min, max) of the idle pause between activities, seconds.
        habits: the subject's grammar probabilities.
    """

    body: BodyProfile
    speed: float
    amplitude: float
    timing_noise: float
    motion_noise_m: float
    pause_s: tuple[float, float]
    habits: Habits = field(repr=False)

    @property
    def subject_id(self) -> int:
        return self.body.subject_id

    @property
    def dominant_side(self) -> str:
        """``"r"`` or ``"l"``: the hand used first."""
        return "r" if self.body.handedness == "right" else "l"


def _habits(mug, phone, biscuit, can, drink, pour_mug, eat_again, cup, solve, work, bottle, tube, laptop):
    return Habits(
        start_weights={
            "mug": mug,
            "phone": phone,
            "biscuit_box": biscuit,
            "can": can,
            "bottle": bottle,
            "test_tube": tube,
            "laptop": laptop,
        },
        can_drink=drink,
        pour_then_mug=pour_mug,
        eat_again=eat_again,
        bottle_to_cup=cup,
        work_then_solve=solve,
        solve_then_work=work,
    )


_MOTION = (
    # speed, amplitude, timing noise, motion noise (m), pause range (s)
    (0.90, 0.95, 0.12, 0.010, (0.4, 1.2)),
    (1.00, 1.00, 0.15, 0.012, (0.5, 1.5)),
    (1.10, 1.05, 0.10, 0.008, (0.6, 1.6)),
    (0.95, 1.10, 0.18, 0.015, (0.3, 1.0)),
    (1.20, 0.90, 0.14, 0.010, (0.8, 2.0)),
    (1.05, 1.00, 0.20, 0.012, (0.5, 1.4)),
)

_HABITS = (
    _habits(3, 1, 1, 3, 0.30, 0.85, 0.30, 0.70, 0.70, 0.30, 2, 1, 1),
    _habits(2, 2, 1, 2, 0.60, 0.70, 0.20, 0.40, 0.60, 0.40, 1, 2, 1),
    _habits(1, 3, 2, 2, 0.45, 0.90, 0.40, 0.60, 0.80, 0.20, 2, 2, 1),
    _habits(2, 1, 3, 2, 0.20, 0.75, 0.50, 0.50, 0.50, 0.50, 1, 1, 2),
    _habits(1, 1, 1, 4, 0.35, 0.95, 0.10, 0.80, 0.65, 0.35, 3, 1, 1),
    _habits(2, 2, 2, 2, 0.50, 0.80, 0.30, 0.30, 0.75, 0.25, 1, 1, 1),
)

DEFAULT_SUBJECTS: tuple[SubjectProfile, ...] = tuple(
    SubjectProfile(body, *motion, habits) for body, motion, habits in zip(DEFAULT_BODIES, _MOTION, _HABITS)
)


def subject_profile(subject: int | SubjectProfile) -> SubjectProfile:
    """The default subject with id 1..6, or ``subject`` itself; unknown ids list the valid ones."""
    if isinstance(subject, SubjectProfile):
        return subject
    valid = [s.subject_id for s in DEFAULT_SUBJECTS]
    if isinstance(subject, bool) or not isinstance(subject, int) or subject not in valid:
        raise ValueError(f"unknown subject {subject!r}; valid subject ids: {valid}")
    return DEFAULT_SUBJECTS[valid.index(subject)]
