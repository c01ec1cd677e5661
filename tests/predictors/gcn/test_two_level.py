"""The two-level 2G-GCN network (``variant="2g_gcn"``) step by step: shapes, the masked entity
graph, messages, the gated segment level, causality, padding, and its boundary targets."""

import numpy as np
import pytest
import torch

from hoi_assist_env.predictors.gcn.features import N_CHANNELS, N_JOINTS
from hoi_assist_env.predictors.gcn.model import N_NEED_HORIZONS, N_NEED_OBJECTS
from hoi_assist_env.predictors.gcn.targets import N_ACTIONS, N_OBJECT_CLASSES
from hoi_assist_env.predictors.gcn.training import boundary_targets
from hoi_assist_env.predictors.gcn.two_level import EntityGraph, TwoLevelGCN, _reverse_within
from hoi_assist_env.vocabulary import OBJECTS

B, T, O = 3, 12, len(OBJECTS)
D = N_JOINTS + 2 * O
SIZES = dict(
    embed_dim=8,
    adjacency_dim=4,
    gcn_dim=6,
    entity_dim=10,
    hidden=12,
    segment_dim=6,
    message_dim=5,
    head_dim=7,
)


def _nodes(seed: int = 0, seen: float = 0.7) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    x = torch.randn((B, T, D, N_CHANNELS), generator=g)
    objects = (torch.rand((B, T, O), generator=g) < seen).float()
    x[..., N_JOINTS:, 4] = objects.repeat_interleave(2, dim=-1)  # both corners of an object together
    x[..., :N_JOINTS, 4] = 1.0
    return x


def _model(bidirectional: bool = False, seed: int = 0) -> TwoLevelGCN:
    torch.manual_seed(seed)
    return TwoLevelGCN(N_JOINTS, O, N_CHANNELS, dropout=0.0, bidirectional=bidirectional, **SIZES).eval()


@pytest.mark.parametrize("bidirectional", [False, True])
def test_shapes_through_every_step(bidirectional):
    model, x = _model(bidirectional), _nodes()
    entities, present = model.encode_entities(x)
    assert entities.shape == (B, T, 1 + O, 10) and present.shape == (B, T, 1 + O)
    assert torch.all(present[..., 0]), "the human is always present"
    torch.testing.assert_close(present[..., 1:].float(), x[..., N_JOINTS::2, 4])
    outputs, (h, s) = model(x)
    assert h.shape == (B, 1 + O, 12) and s.shape == (B, 1 + O, 6)
    assert outputs["current_action"].shape == outputs["next_action"].shape == (B, T, N_ACTIONS)
    assert outputs["current_object"].shape == outputs["next_object"].shape == (B, T, N_OBJECT_CLASSES)
    assert outputs["horizon"].shape == outputs["boundary"].shape == (B, T)
    assert outputs["needs"].shape == (B, T, N_NEED_OBJECTS, N_NEED_HORIZONS)
    assert torch.all(torch.diff(outputs["needs"], dim=-1) >= 0), "need logits non-decreasing in the horizon"


def test_entity_adjacency_rows_are_a_softmax_over_the_present_entities():
    torch.manual_seed(1)
    graph = EntityGraph(entity_dim=6, adjacency_dim=3)
    entities = torch.randn(2, 4, 1 + O, 6)
    present = torch.rand(2, 4, 1 + O) < 0.5
    present[..., 0] = True
    a = graph.adjacency(entities, present)
    torch.testing.assert_close(a.sum(-1), torch.ones(2, 4, 1 + O))
    assert torch.all(a[~present.unsqueeze(-2).expand_as(a)] == 0), "no weight on an absent entity"


def test_causal_outputs_ignore_the_future_and_bidirectional_ones_do_not():
    x = _nodes(3)
    changed = x.clone()
    changed[:, 7:, :, :4] = torch.randn_like(changed[:, 7:, :, :4]) * 3.0
    for bidirectional in (False, True):
        model = _model(bidirectional, seed=3)
        with torch.no_grad():
            a, _ = model(x)
            b, _ = model(changed)
        past_same = all(torch.equal(a[k][:, :7], b[k][:, :7]) for k in a)
        assert past_same != bidirectional
        assert not torch.equal(a["next_action"][:, 7:], b["next_action"][:, 7:])


def test_frame_by_frame_equals_one_pass():
    model, x = _model(seed=4), _nodes(4)
    with torch.no_grad():
        whole, _ = model(x)
        state, parts = None, []
        for t in range(T):
            out, state = model(x[:, t : t + 1], state)
            parts.append(out)
    for key in whole:
        torch.testing.assert_close(torch.cat([p[key] for p in parts], dim=1), whole[key])


def test_an_absent_object_keeps_its_frame_level_state():
    model, x = _model(seed=5), _nodes(5, seen=1.0)
    x[:, 5:, N_JOINTS : N_JOINTS + 2, 4] = 0.0  # the first object unseen from frame 5 on
    with torch.no_grad():
        entities, present = model.encode_entities(x)
        states, _, _ = model.forward_recurrence(entities, present)
    h = states[..., : model.forward_recurrence.hidden]
    assert torch.equal(h[:, 5:, 1], h[:, 4:5, 1].expand(-1, T - 5, -1)), "frozen while unseen"
    assert not torch.equal(h[:, 5, 2], h[:, 4, 2]), "a seen object's state moves"


@pytest.mark.parametrize("bias, moves", [(-60.0, False), (60.0, True)])
def test_the_segment_level_moves_only_at_boundaries(bias, moves):
    model, x = _model(seed=6), _nodes(6)
    recurrence = model.forward_recurrence
    with torch.no_grad():
        recurrence.boundary.weight.zero_()
        recurrence.boundary.bias.fill_(bias)
        entities, present = model.encode_entities(x)
        states, boundary, _ = recurrence(entities, present)
    s = states[..., recurrence.hidden :]
    assert torch.all(boundary == bias)
    held = bool(torch.all(s.abs() < 1e-20))  # sigmoid(-60) ~ 1e-26
    assert held != moves, "beta ~ 0 holds the zero initial state; beta ~ 1 updates it"


def test_padding_never_reaches_a_valid_frame_in_either_direction():
    model, x = _model(bidirectional=True, seed=7), _nodes(7)
    lengths = torch.tensor([T, 8, 5])
    padded = x.clone()
    for b, n in enumerate(lengths.tolist()):
        padded[b, n:] = torch.randn_like(padded[b, n:]) * 5.0
    with torch.no_grad():
        batch, _ = model(padded, lengths=lengths)
        for b, n in enumerate(lengths.tolist()):
            alone, _ = model(x[b : b + 1, :n])
            for key in ("next_action", "current_object", "boundary"):
                torch.testing.assert_close(batch[key][b, :n], alone[key][0])


def test_reverse_within_each_length():
    x = torch.arange(10.0).view(2, 5)
    torch.testing.assert_close(
        _reverse_within(x, torch.tensor([3, 5])), torch.tensor([[2.0, 1, 0, 3, 4], [9, 8, 7, 6, 5]])
    )
    torch.testing.assert_close(_reverse_within(x, None), x.flip(1))


def test_boundary_targets_by_hand():
    labels = np.array([4] * 8 + [2] * 7 + [-1] * 2 + [3] * 3)
    y = boundary_targets(labels, frames=2)
    expected = [np.nan] * 2 + [0.0] * 6 + [1, 1] + [0.0] * 5 + [np.nan] * 2 + [1, 1, 0]
    np.testing.assert_array_equal(y, np.array(expected, dtype=np.float32))


def test_crop_features_are_held_between_crop_sets_and_zero_before_and_for_unseen_entities():
    from hoi_assist_env.predictors.gcn.two_level import CropEncoder, held_crop_features

    torch.manual_seed(8)
    encoder = CropEncoder(out_dim=5)
    crops = torch.randint(1, 255, (2, 3, 1 + O, 16, 16, 3), dtype=torch.uint8)
    crops[:, :, 4] = 0  # an entity not seen: a blank crop
    index = torch.tensor([[-1, 0, 0, 1, 2, 2], [0, 0, 1, 1, 1, 2]])
    with torch.no_grad():
        held = held_crop_features(encoder, crops, index)
        direct = encoder(crops)
    assert held.shape == (2, 6, 1 + O, 5)
    assert torch.all(held[0, 0] == 0) and torch.all(held[:, :, 4] == 0)
    torch.testing.assert_close(held[0, 2], direct[0, 0])
    torch.testing.assert_close(held[1, 4], direct[1, 1])


def test_the_visual_stream_reaches_the_outputs_and_is_required():
    torch.manual_seed(9)
    model = TwoLevelGCN(N_JOINTS, O, N_CHANNELS, dropout=0.0, visual_dim=4, **SIZES).eval()
    x = _nodes(9)
    crops = torch.randint(0, 255, (B, 2, 1 + O, 16, 16, 3), dtype=torch.uint8)
    index = torch.zeros((B, T), dtype=torch.long)
    with torch.no_grad():
        a, _ = model(x, crops=(crops, index))
        b, _ = model(x, crops=(crops, torch.ones_like(index)))
    assert not torch.allclose(a["next_action"], b["next_action"])
    with pytest.raises(ValueError, match="visual stream"):
        model(x)
