"""The 2G-GCN network layer by layer: shapes, the adjacency's rows, causality."""

import pytest
import torch

from hoi_assist_env.predictors.gcn.features import N_CHANNELS, N_NODES
from hoi_assist_env.predictors.gcn.model import (
    GeometricGCN,
    GraphConvolution,
    LearnedAdjacency,
    NodeEmbedding,
)
from hoi_assist_env.predictors.gcn.targets import N_ACTIONS, N_OBJECT_CLASSES

B, T = 3, 11
SIZES = dict(embed_dim=8, adjacency_dim=4, gcn_dim=6, frame_dim=12, hidden=10, head_dim=7, dropout=0.0)


def _nodes(seed: int = 0) -> torch.Tensor:
    return torch.randn((B, T, N_NODES, N_CHANNELS), generator=torch.Generator().manual_seed(seed))


@pytest.mark.parametrize("bidirectional", [False, True])
def test_shapes_through_every_layer(bidirectional):
    torch.manual_seed(0)
    model = GeometricGCN(N_NODES, N_CHANNELS, gcn_layers=2, bidirectional=bidirectional, **SIZES).eval()
    x = _nodes()
    embedded = model.embedding(x)
    assert embedded.shape == (B, T, N_NODES, 8)
    assert torch.all(embedded >= 0)  # Eq. 1 ends in a ReLU
    adjacency = model.adjacency(embedded)
    assert adjacency.shape == (B, T, N_NODES, N_NODES)
    m = model.gcn[0](adjacency, embedded)
    assert m.shape == (B, T, N_NODES, 6)
    assert model.gcn[1](adjacency, m).shape == (B, T, N_NODES, 6)
    frames, adjacency_again = model.encode_frames(x)
    assert frames.shape == (B, T, 12)
    torch.testing.assert_close(adjacency_again, adjacency)
    outputs, state = model(x)
    directions = 2 if bidirectional else 1
    assert state.shape == (directions, B, 10)
    assert outputs["current_action"].shape == outputs["next_action"].shape == (B, T, N_ACTIONS)
    assert outputs["current_object"].shape == outputs["next_object"].shape == (B, T, N_OBJECT_CLASSES)
    assert outputs["horizon"].shape == (B, T)


def test_adjacency_rows_sum_to_one_and_depend_on_the_frame():
    torch.manual_seed(1)
    adjacency = LearnedAdjacency(embed_dim=8, adjacency_dim=4)
    embedded = NodeEmbedding(N_CHANNELS, 8)(_nodes(1))
    a = adjacency(embedded)
    torch.testing.assert_close(a.sum(dim=-1), torch.ones(B, T, N_NODES))
    assert torch.all(a > 0)
    assert not torch.allclose(a[0, 0], a[0, 1]), "a learned adjacency differs from frame to frame"


def test_graph_convolution_is_a_times_g_times_w_plus_the_self_term():
    torch.manual_seed(2)
    layer = GraphConvolution(4, 3)
    a = torch.softmax(torch.randn(5, 5), dim=-1)
    g = torch.randn(5, 4)
    expected = torch.relu(
        a @ g @ layer.weight.weight.T + g @ layer.self_weight.weight.T + layer.self_weight.bias
    )
    torch.testing.assert_close(layer(a, g), expected)


def test_causal_outputs_ignore_the_future_and_bidirectional_ones_do_not():
    x = _nodes(3)
    changed = x.clone()
    changed[:, 6:] = torch.randn_like(changed[:, 6:]) * 3.0
    for bidirectional in (False, True):
        torch.manual_seed(3)
        model = GeometricGCN(N_NODES, N_CHANNELS, bidirectional=bidirectional, **SIZES).eval()
        with torch.no_grad():
            a, _ = model(x)
            b, _ = model(changed)
        past_same = all(torch.equal(a[k][:, :6], b[k][:, :6]) for k in a)
        assert past_same != bidirectional
        assert not torch.equal(a["next_action"][:, 6:], b["next_action"][:, 6:])


def test_causal_state_continues_the_sequence():
    torch.manual_seed(4)
    model = GeometricGCN(N_NODES, N_CHANNELS, **SIZES).eval()
    x = _nodes(4)
    with torch.no_grad():
        whole, _ = model(x)
        state, steps = None, []
        for t in range(T):
            out, state = model(x[:, t : t + 1], state)
            steps.append(out["next_object"])
    torch.testing.assert_close(torch.cat(steps, dim=1), whole["next_object"], rtol=1e-5, atol=1e-6)


def test_bad_sizes_are_refused():
    with pytest.raises(ValueError, match="gcn_layers"):
        GeometricGCN(N_NODES, N_CHANNELS, gcn_layers=0)


def test_the_need_head_is_non_decreasing_and_trains_only_itself():
    from hoi_assist_env.predictors.gcn.model import N_NEED_HORIZONS, N_NEED_OBJECTS

    torch.manual_seed(0)
    model = GeometricGCN(N_NODES, N_CHANNELS, **SIZES)
    outputs, _ = model(_nodes())
    needs = outputs["needs"]
    assert needs.shape == (B, T, N_NEED_OBJECTS, N_NEED_HORIZONS)
    assert torch.all(torch.diff(needs, dim=-1) >= 0)  # so are its sigmoids
    torch.sigmoid(needs).sum().backward()
    trunk = model.trunk_parameters()
    assert all(p.grad is None or torch.all(p.grad == 0) for p in trunk), "the need loss reaches the trunk"
    assert all(p.grad is not None and torch.any(p.grad != 0) for p in model.needs.parameters())
    assert len(trunk) + len(list(model.needs.parameters())) == len(list(model.parameters()))
