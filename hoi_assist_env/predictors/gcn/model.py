"""The network: the second paper's modified 2G-GCN (Section III-B, Eqs. 1-5) in PyTorch.

Shapes: B sequences, T frames, D nodes, C = 5 input channels per node.

1. :class:`NodeEmbedding` (Eq. 1): ``n~ = relu(W2 relu(W1 n + b1) + b2)`` per node,
   (B, T, D, C) -> (B, T, D, E).
2. :class:`LearnedAdjacency` (Eq. 2): ``A_t(i, j) = theta(n~_i)^T phi(n~_j)`` with theta and phi
   1x1 projections (linear maps shared by all nodes), then a softmax over j so that every row
   sums to 1 (2G-GCN's normalisation; we also divide by sqrt of the projection size, the usual
   scaled dot product), (B, T, D, E) -> (B, T, D, D).
3. :class:`GraphConvolution` (Eq. 3): ``M = relu(A G W + G W_self)``, (B, T, D, E) ->
   (B, T, D, G); the self term is ours (see the class); ``gcn_layers`` of them share one
   adjacency.
4. Per frame, M is flattened (node identity matters: which joint, which object's corner) and
   mapped to ``frame_dim`` features with a ReLU: (B, T, D * G) -> (B, T, F).
5. The temporal model: a GRU over frames, one direction (causal: the output at t depends on
   frames <= t only; the online predictor keeps its hidden state between frames) or both
   (``bidirectional``: 2G-GCN's choice, offline only), (B, T, F) -> (B, T, H) or (B, T, 2 H).
6. Output branches (Eqs. 4-5): ``W2 relu(W1 h)`` per branch, softmax over classes, for the
   current action, current object, next action and next object (the detection and prediction
   heads), plus a horizon head (log1p of the seconds until the next segment starts).
7. The need head (ours; the label shift generalised from "the next segment" to "each object's
   next need"): one logit per fetchable object and need horizon, (B, T, H) -> (B, T, K, J),
   made non-decreasing along the horizons (the first logit plus cumulative softplus
   increments), so that its sigmoids are a valid need forecast. It reads the temporal model's
   output with the gradient stopped: the need loss trains the head only, and the rest of the
   network -- and so detection and next-segment prediction -- learns exactly as without it.
   The paper writes one more ReLU before the softmax; we leave it out (it would clip every
   negative logit to 0 and make those classes indistinguishable).
"""

from __future__ import annotations

import math

import torch
from torch import nn

from hoi_assist_env.predictors.base import NEED_HORIZONS_S
from hoi_assist_env.predictors.gcn.targets import N_ACTIONS, N_OBJECT_CLASSES
from hoi_assist_env.vocabulary import FETCHABLE_OBJECTS

N_NEED_OBJECTS, N_NEED_HORIZONS = len(FETCHABLE_OBJECTS), len(NEED_HORIZONS_S)

HEADS = ("current_action", "current_object", "next_action", "next_object")


class NodeEmbedding(nn.Module):
    """Eq. 1: two fully connected layers with ReLU, applied to every node."""

    def __init__(self, in_channels: int, embed_dim: int) -> None:
        super().__init__()
        self.fc1 = nn.Linear(in_channels, embed_dim)
        self.fc2 = nn.Linear(embed_dim, embed_dim)

    def forward(self, nodes: torch.Tensor) -> torch.Tensor:
        """(..., D, C) -> (..., D, E)."""
        return torch.relu(self.fc2(torch.relu(self.fc1(nodes))))


class LearnedAdjacency(nn.Module):
    """Eq. 2: a data-dependent adjacency from theta/phi projections, rows softmax-normalised."""

    def __init__(self, embed_dim: int, adjacency_dim: int) -> None:
        super().__init__()
        self.theta = nn.Linear(embed_dim, adjacency_dim)
        self.phi = nn.Linear(embed_dim, adjacency_dim)
        self.scale = 1.0 / math.sqrt(adjacency_dim)

    def forward(self, embedded: torch.Tensor) -> torch.Tensor:
        """(..., D, E) -> (..., D, D), every row summing to 1."""
        scores = self.theta(embedded) @ self.phi(embedded).transpose(-1, -2)
        return torch.softmax(scores * self.scale, dim=-1)


class GraphConvolution(nn.Module):
    """Eq. 3, ``A G W``, plus a self term: ``relu(A G W + G W_self)``.

    The self term is our addition: at initialisation the softmax adjacency is nearly uniform,
    so ``A G`` alone replaces every node by the mean of all nodes and erases which node is
    which (training then stalls at the class priors); the skip keeps each node's own features,
    as the residual connections of adaptive-graph skeleton networks do.
    """

    def __init__(self, in_dim: int, out_dim: int) -> None:
        super().__init__()
        self.weight = nn.Linear(in_dim, out_dim, bias=False)
        self.self_weight = nn.Linear(in_dim, out_dim)

    def forward(self, adjacency: torch.Tensor, nodes: torch.Tensor) -> torch.Tensor:
        """(..., D, D), (..., D, E) -> (..., D, G)."""
        return torch.relu(adjacency @ self.weight(nodes) + self.self_weight(nodes))


class Branch(nn.Module):
    """One output branch (Eqs. 4-5 without the last ReLU): logits ``W2 relu(W1 h)``."""

    def __init__(self, in_dim: int, hidden: int, out_dim: int) -> None:
        super().__init__()
        self.fc1 = nn.Linear(in_dim, hidden)
        self.fc2 = nn.Linear(hidden, out_dim)

    def forward(self, h: torch.Tensor) -> torch.Tensor:
        return self.fc2(torch.relu(self.fc1(h)))


def geometry_level(
    in_channels: int, embed_dim: int, adjacency_dim: int, gcn_dim: int, gcn_layers: int
) -> tuple[NodeEmbedding, LearnedAdjacency, nn.ModuleList]:
    """Stages 1-3's modules (Eqs. 1-3), built in this order: node embedding, adjacency, the
    ``gcn_layers`` graph convolutions sharing it (the two networks of ``gcn`` both start so)."""
    if gcn_layers < 1:
        raise ValueError(f"gcn_layers must be >= 1, got {gcn_layers}")
    dims = [embed_dim] + [gcn_dim] * gcn_layers
    return (
        NodeEmbedding(in_channels, embed_dim),
        LearnedAdjacency(embed_dim, adjacency_dim),
        nn.ModuleList(GraphConvolution(a, b) for a, b in zip(dims[:-1], dims[1:])),
    )


def run_geometry_level(
    embedding: NodeEmbedding, adjacency: LearnedAdjacency, layers: nn.ModuleList, nodes: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """(..., D, C) node features -> ((..., D, G) graph features, (..., D, D) adjacency)."""
    m = embedding(nodes)
    a = adjacency(m)
    for layer in layers:
        m = layer(a, m)
    return m, a


class GeometricGCN(nn.Module):
    """The whole network; see the module docstring for each stage and its shapes."""

    def __init__(
        self,
        n_nodes: int,
        in_channels: int,
        embed_dim: int = 16,
        adjacency_dim: int = 8,
        gcn_dim: int = 16,
        gcn_layers: int = 1,
        frame_dim: int = 128,
        hidden: int = 64,
        head_dim: int = 64,
        dropout: float = 0.2,
        bidirectional: bool = False,
    ) -> None:
        super().__init__()
        self.embedding, self.adjacency, self.gcn = geometry_level(
            in_channels, embed_dim, adjacency_dim, gcn_dim, gcn_layers
        )
        self.frame = nn.Linear(n_nodes * gcn_dim, frame_dim)
        self.frame_norm = nn.LayerNorm(frame_dim)
        self.dropout = nn.Dropout(dropout)
        self.gru = nn.GRU(frame_dim, hidden, batch_first=True, bidirectional=bidirectional)
        out = hidden * (2 if bidirectional else 1)
        self.branches = nn.ModuleDict(
            {
                "current_action": Branch(out, head_dim, N_ACTIONS),
                "current_object": Branch(out, head_dim, N_OBJECT_CLASSES),
                "next_action": Branch(out, head_dim, N_ACTIONS),
                "next_object": Branch(out, head_dim, N_OBJECT_CLASSES),
                "horizon": Branch(out, head_dim, 1),
            }
        )
        self.bidirectional = bidirectional
        # Initialised from its own generator: the other weights, and the dropout masks drawn
        # after them in training, are those of a network without the need head.
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(torch.initial_seed() + 1)
            self.needs = Branch(out, head_dim, N_NEED_OBJECTS * N_NEED_HORIZONS)

    def trunk_parameters(self) -> list[nn.Parameter]:
        """Every parameter but the need head's (they are clipped apart in training)."""
        need = {id(p) for p in self.needs.parameters()}
        return [p for p in self.parameters() if id(p) not in need]

    def heads(self, h: torch.Tensor) -> dict[str, torch.Tensor]:
        """The output branches on the temporal model's output ``h`` (B, T, H): the four heads'
        logits, ``"horizon"`` (B, T) and ``"needs"`` (B, T, K, J) non-decreasing logits."""
        outputs = {name: branch(h) for name, branch in self.branches.items()}
        outputs["horizon"] = outputs["horizon"].squeeze(-1)
        raw = self.needs(h.detach()).unflatten(-1, (N_NEED_OBJECTS, N_NEED_HORIZONS))
        steps = torch.nn.functional.softplus(raw[..., 1:])
        outputs["needs"] = torch.cat([raw[..., :1], raw[..., :1] + torch.cumsum(steps, dim=-1)], dim=-1)
        return outputs

    def encode_frames(self, nodes: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(B, T, D, C) node features -> ((B, T, F) frame features, (B, T, D, D) adjacency)."""
        m, adjacency = run_geometry_level(self.embedding, self.adjacency, self.gcn, nodes)
        frames = torch.relu(self.frame_norm(self.frame(m.flatten(-2))))
        return self.dropout(frames), adjacency

    def forward(
        self, nodes: torch.Tensor, state: torch.Tensor | None = None
    ) -> tuple[dict[str, torch.Tensor], torch.Tensor]:
        """(B, T, D, C) -> (outputs, final GRU state).

        ``outputs``: see :meth:`heads`; ``state`` is the GRU's (directions, B, H) initial state
        (zeros when None), and the returned one continues the sequence (causal mode, online use).
        """
        frames, _ = self.encode_frames(nodes)
        h, state = self.gru(frames, state)
        return self.heads(h), state
