"""Recognising enrolled people by bone lengths (``predictors.person``)."""

import numpy as np
import pytest

from hoi_assist_env.predictors.person import BONES, PersonIdentifier, bone_lengths
from tests.predictors.test_forecasts import _episode

# a standing skeleton (11 joints, torso frame, metres) for a person of scale 1
_BASE = np.array(
    [
        [0.0, 0.45, 0.0],  # head
        [0.0, 0.25, 0.0],  # neck
        [0.0, 0.0, 0.0],  # torso
        [-0.2, 0.22, 0.0],  # shoulder l
        [-0.25, -0.08, 0.0],  # elbow l
        [-0.27, -0.38, 0.05],  # hand l
        [0.2, 0.22, 0.0],  # shoulder r
        [0.25, -0.08, 0.0],  # elbow r
        [0.27, -0.38, 0.05],  # hand r
        [-0.15, -0.28, 0.0],  # hip l
        [0.15, -0.28, 0.0],  # hip r
    ]
)


def _skeletons(scale: float, n: int, rng: np.random.Generator, sigma: float = 0.01) -> np.ndarray:
    return scale * _BASE[None] + rng.normal(0.0, sigma, size=(n, *_BASE.shape))


def _enrolled(scales: dict[int, float], rng) -> PersonIdentifier:
    episodes = []
    for person, scale in scales.items():
        ep = _episode([0] * 300, person)
        ep.subject_id = person
        ep.skeleton_3d = _skeletons(scale, 300, rng).astype(np.float32)
        episodes.append(ep)
    ident = PersonIdentifier(min_frames=30)
    ident.fit(episodes)
    return ident


def test_bone_lengths_are_the_joint_distances():
    lengths = bone_lengths(_BASE)
    a, b = BONES[2]
    assert lengths.shape == (len(BONES),)
    assert lengths[2] == pytest.approx(np.linalg.norm(_BASE[a] - _BASE[b]))


def test_enrolled_people_are_recognised_and_strangers_are_not():
    rng = np.random.default_rng(0)
    ident = _enrolled({1: 0.92, 2: 1.0, 3: 1.08}, rng)
    assert ident.person_ids.tolist() == [1, 2, 3]
    for person, scale in ((1, 0.92), (2, 1.0), (3, 1.08)):
        ident.reset()
        names = [ident.observe(s) for s in _skeletons(scale, 60, rng)]
        assert names[:29] == [None] * 29, "nobody is named before min_frames frames"
        assert names[-1] == person
    for stranger in (0.84, 1.16):  # as far from the nearest enrolled person as 1 is from 2
        ident.reset()
        names = [ident.observe(s) for s in _skeletons(stranger, 200, rng)]
        assert names[-1] is None, f"a person of scale {stranger} is a stranger"


def test_missing_joints_are_skipped_and_an_unmeasurable_person_is_not_enrolled():
    rng = np.random.default_rng(1)
    ident = _enrolled({1: 0.92, 2: 1.08}, rng)
    ident.reset()
    for s in _skeletons(1.08, 60, rng):
        s[5] = np.nan  # the left hand is never seen
        ident.observe(s)
    assert ident.person is None, "the forearm was never measured"
    ep = _episode([0] * 10, 0)  # all joints at the origin
    ident.fit([ep])
    assert ident.person_ids.size == 0


def test_restore_refuses_malformed_state():
    ident = PersonIdentifier()
    with pytest.raises(ValueError, match="must be"):
        ident.restore(np.array([1, 2]), np.ones((2, 3)))
    with pytest.raises(ValueError, match="finite positive"):
        ident.restore(np.array([1]), np.full((1, len(BONES)), np.nan))
    with pytest.raises(ValueError, match="distinct"):
        ident.restore(np.array([1, 1]), np.ones((2, len(BONES))))
    with pytest.raises(ValueError, match="min_frames"):
        PersonIdentifier(min_frames=0)
