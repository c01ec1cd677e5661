"""Human body dimensions from height and mass (Drillis & Contini; Dempster via Winter).

Every length is a fraction of body height ``H`` and every segment mass a fraction of body mass
``M``, as tabulated in Winter, *Biomechanics and Motor Control of Human Movement*. The six
default subjects differ in height, mass and handedness, so the first paper's
leave-one-subject-out protocol has six distinct bodies to work with.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

#: Segment lengths as fractions of body height H.
LENGTH_FRACTIONS: dict[str, float] = {
    "shoulder_width": 0.259,  # biacromial
    "chest_width": 0.174,
    "hip_width": 0.191,
    "upper_arm": 0.186,
    "forearm": 0.146,
    "hand": 0.108,
    "torso": 0.288,  # hip (0.530 H) -> shoulder (0.818 H)
    "neck": 0.052,  # shoulder -> chin (0.870 H)
    "head": 0.130,  # chin -> vertex
    "thigh": 0.245,  # hip (0.530 H) -> knee (0.285 H)
    "shank": 0.246,  # knee (0.285 H) -> ankle (0.039 H)
    "ankle_height": 0.039,
    "foot": 0.152,
}

#: Segment masses as fractions of body mass M.
MASS_FRACTIONS: dict[str, float] = {
    "head_neck": 0.081,
    "trunk": 0.497,
    "upper_arm": 0.028,
    "forearm": 0.016,
    "hand": 0.006,
    "thigh": 0.100,
    "shank": 0.0465,
    "foot": 0.0145,
}

#: Centre of mass from the proximal end, as a fraction of segment length.
COM_FRACTIONS: dict[str, float] = {"upper_arm": 0.436, "forearm": 0.430, "hand": 0.506}

Handedness = Literal["right", "left"]


@dataclass(frozen=True)
class BodyProfile:
    """The physical body of one subject.

    Attributes:
        subject_id: 1-based subject number (the first paper's six subjects are 1..6).
        height_m: standing body height H in metres.
        mass_kg: body mass M in kilograms.
        handedness: dominant hand, ``"right"`` or ``"left"``.
        shirt_rgba: clothing colour, so subjects are told apart in video.
    """

    subject_id: int
    height_m: float
    mass_kg: float
    handedness: Handedness
    shirt_rgba: tuple[float, float, float, float]

    def __post_init__(self) -> None:
        if not 1.2 <= self.height_m <= 2.2:
            raise ValueError(f"height_m must be within 1.2..2.2 m, got {self.height_m}")
        if not 30.0 <= self.mass_kg <= 200.0:
            raise ValueError(f"mass_kg must be within 30..200 kg, got {self.mass_kg}")
        if self.handedness not in ("right", "left"):
            raise ValueError(f"handedness must be 'right' or 'left', got {self.handedness!r}")

    def length(self, segment: str) -> float:
        """Length of ``segment`` in metres (a key of :data:`LENGTH_FRACTIONS`)."""
        try:
            return LENGTH_FRACTIONS[segment] * self.height_m
        except KeyError:
            raise KeyError(f"unknown segment {segment!r}; valid: {sorted(LENGTH_FRACTIONS)}") from None

    def mass(self, segment: str) -> float:
        """Mass of ``segment`` in kilograms (a key of :data:`MASS_FRACTIONS`)."""
        try:
            return MASS_FRACTIONS[segment] * self.mass_kg
        except KeyError:
            raise KeyError(f"unknown segment {segment!r}; valid: {sorted(MASS_FRACTIONS)}") from None


#: The six default subjects: heights 1.58-1.91 m, two of them left-handed.
DEFAULT_BODIES: tuple[BodyProfile, ...] = (
    BodyProfile(1, 1.58, 54.0, "right", (0.75, 0.20, 0.25, 1.0)),
    BodyProfile(2, 1.65, 61.0, "right", (0.20, 0.45, 0.75, 1.0)),
    BodyProfile(3, 1.71, 66.0, "left", (0.25, 0.60, 0.30, 1.0)),
    BodyProfile(4, 1.76, 74.0, "right", (0.55, 0.35, 0.65, 1.0)),
    BodyProfile(5, 1.83, 83.0, "right", (0.85, 0.60, 0.15, 1.0)),
    BodyProfile(6, 1.91, 92.0, "left", (0.30, 0.30, 0.32, 1.0)),
)


def body_profile(subject: int | BodyProfile) -> BodyProfile:
    """Return the :class:`BodyProfile` of a default subject id (1..6), or ``subject`` itself."""
    if isinstance(subject, BodyProfile):
        return subject
    valid = [b.subject_id for b in DEFAULT_BODIES]
    if isinstance(subject, bool) or not isinstance(subject, int) or subject not in valid:
        raise ValueError(f"unknown subject {subject!r}; valid subject ids: {valid}")
    return DEFAULT_BODIES[valid.index(subject)]
