"""2G-GCN's two-level model (``variant="2g_gcn"``): the geometric graph, then entities that
interact, under a frame-level and a segment-level recurrence.

Written after the descriptions of 2G-GCN (a geometry-level graph of keypoints under a
fusion-level graph of entities) and of ASSIGN, whose temporal model it inherits (per-entity
frame-level recurrent units that exchange messages, under segment-level units driven by a learned
segmentation); not after either's code. Shapes: B sequences, T frames, D nodes with C channels,
E = 1 + O entities (the human, then the vocabulary's objects in ``OBJECTS`` order).

1. Geometry level (``model.py``, the second paper's Eqs. 1-3): node embedding, learned adjacency,
   graph convolution over every node of a frame: (B, T, D, C) -> (B, T, D, G).
2. Entities (:class:`EntityFeatures`): the human's nodes (its joints and the two corners of its
   box) flattened and mapped to F features; each object's two corner nodes flattened, with a
   learned embedding of its slot (which object it is), mapped by one shared layer; LayerNorm and
   ReLU: (B, T, E, F). An object is present where its corners are seen; the human always is.
   With the visual stream (``visual_dim`` V > 0), each entity's crop of the observer image
   (``perception.crops``; the last crop set a frame holds) is embedded by :class:`CropEncoder`, a
   small CNN trained with the network, and concatenated to that entity's geometry before its
   layer -- the second paper's fusion of visual features from each box with the geometric ones.
3. Fusion level (:class:`EntityGraph`): a learned adjacency over the entities, absent ones
   masked out of every row's softmax, and a graph convolution with the self term:
   (B, T, E, F) -> (B, T, E, F).
4. Frame level (:class:`TwoLevelRecurrence`): at each frame the human receives the present
   objects' previous states weighted by attention (scaled dot product of a query from its own
   state against keys from theirs); every object receives a message from the human's previous
   state; one GRU cell for the human and one shared by the objects update each entity's state
   from [features, message]; an absent object keeps its state. -> (B, T, E, H).
5. Segment level: a boundary probability ``beta_t = sigmoid(w [h_t^human, s_{t-1}^human])`` --
   the learned segmentation, trained against the true segment starts -- gates a GRU cell shared
   by all entities, ``s_t = s_{t-1} + beta_t (GRU(h_t, s_{t-1}) - s_{t-1})``: the segment-level
   state moves at segment boundaries and holds within a segment. -> (B, T, E, S).
6. Read-out (:class:`EntityReadOut`): each entity's ``r = [h, s]``; ``z = [r^human, the present
   objects' r pooled by a learned attention]`` feeds the action branches, the horizon head and
   the need head (which reads ``z`` detached, as in ``model.py``); each object class's logit is
   scored from that object's own ``r`` with ``z`` (a pointer over the entities), the ``none``
   class's from ``z``.

``bidirectional=True`` runs steps 4-5 a second time backwards over each sequence (its own cells)
and the read-out sees both directions' states: offline only. Causal otherwise: the outputs at t
depend on frames <= t, and ``forward``'s returned state continues a sequence frame by frame.
"""

from __future__ import annotations

import math

import torch
from torch import nn

from hoi_assist_env.predictors.gcn.model import (
    N_NEED_HORIZONS,
    N_NEED_OBJECTS,
    Branch,
    GraphConvolution,
    geometry_level,
    run_geometry_level,
)
from hoi_assist_env.predictors.gcn.targets import N_ACTIONS

#: (h, s): frame-level (B, E, H) and segment-level (B, E, S) states of one direction
State = tuple[torch.Tensor, torch.Tensor]
PRESENT_CHANNEL = 4


class CropEncoder(nn.Module):
    """(..., 16, 16, 3) uint8 crops -> (..., V) features: two stride-2 3x3 convolutions (16 -> 8
    -> 4 pixels, ``channels`` wide) with ReLU, flattened (where in the box things are matters),
    one fully connected layer with ReLU. Trained from scratch with the network (no downloaded
    weights); an all-zero crop (an entity not seen) gives zeros."""

    def __init__(self, out_dim: int, channels: tuple[int, int] = (16, 32), crop_px: int = 16) -> None:
        super().__init__()
        self.conv1 = nn.Conv2d(3, channels[0], 3, stride=2, padding=1)
        self.conv2 = nn.Conv2d(channels[0], channels[1], 3, stride=2, padding=1)
        self.fc = nn.Linear(channels[1] * (crop_px // 4) ** 2, out_dim)
        self.crop_px = crop_px

    def forward(self, crops: torch.Tensor) -> torch.Tensor:
        lead, px = crops.shape[:-3], self.crop_px
        seen = crops.reshape(*lead, -1).amax(dim=-1, keepdim=True) > 0
        x = crops.reshape(-1, px, px, 3).permute(0, 3, 1, 2).float() / 255.0 - 0.5
        x = torch.relu(self.conv2(torch.relu(self.conv1(x))))
        features = torch.relu(self.fc(x.flatten(1))).reshape(*lead, -1)
        return features * seen


def held_crop_features(encoder: CropEncoder, crops: torch.Tensor, crop_index: torch.Tensor) -> torch.Tensor:
    """(B, T, E, V) the features of the crop set each frame holds, from (B, S, E, 16, 16, 3)
    crop sets and (B, T) indices into them (-1: none yet -> zeros); the CNN runs once per set."""
    features = encoder(crops)  # (B, S, E, V)
    index = crop_index.clamp(min=0)
    held = torch.gather(features, 1, index[:, :, None, None].expand(-1, -1, *features.shape[2:]))
    return held * (crop_index >= 0)[:, :, None, None]


class EntityFeatures(nn.Module):
    """Step 2: node features grouped into entity features (B, T, D, G) [+ (B, T, E, V) visual
    features] -> (B, T, E, F)."""

    def __init__(
        self,
        n_human_nodes: int,
        n_objects: int,
        node_dim: int,
        entity_dim: int,
        slot_dim: int = 8,
        visual_dim: int = 0,
    ):
        super().__init__()
        self.n_human_nodes, self.n_objects = n_human_nodes, n_objects
        self.human = nn.Linear(n_human_nodes * node_dim + visual_dim, entity_dim)
        self.slot = nn.Embedding(n_objects, slot_dim)
        self.object = nn.Linear(2 * node_dim + slot_dim + visual_dim, entity_dim)
        self.norm = nn.LayerNorm(entity_dim)

    def forward(self, nodes: torch.Tensor, visual: torch.Tensor | None = None) -> torch.Tensor:
        human = nodes[..., : self.n_human_nodes, :].flatten(-2)
        corners = nodes[..., self.n_human_nodes :, :].unflatten(-2, (self.n_objects, 2)).flatten(-2)
        objects = [corners, self.slot.weight.expand(*corners.shape[:-1], -1)]
        if visual is not None:
            human = torch.cat([human, visual[..., 0, :]], dim=-1)
            objects.append(visual[..., 1:, :])
        human, objects = self.human(human), self.object(torch.cat(objects, dim=-1))
        return torch.relu(self.norm(torch.cat([human.unsqueeze(-2), objects], dim=-2)))


class EntityGraph(nn.Module):
    """Step 3: one graph convolution over the entities with a presence-masked learned adjacency."""

    def __init__(self, entity_dim: int, adjacency_dim: int) -> None:
        super().__init__()
        self.theta = nn.Linear(entity_dim, adjacency_dim)
        self.phi = nn.Linear(entity_dim, adjacency_dim)
        self.scale = 1.0 / math.sqrt(adjacency_dim)
        self.conv = GraphConvolution(entity_dim, entity_dim)

    def adjacency(self, entities: torch.Tensor, present: torch.Tensor) -> torch.Tensor:
        """(..., E, E), each row a softmax over the present entities (the human always is)."""
        scores = self.theta(entities) @ self.phi(entities).transpose(-1, -2) * self.scale
        return torch.softmax(scores.masked_fill(~present.unsqueeze(-2), -math.inf), dim=-1)

    def forward(self, entities: torch.Tensor, present: torch.Tensor) -> torch.Tensor:
        return self.conv(self.adjacency(entities, present), entities)


class PairBranch(nn.Module):
    """A :class:`~hoi_assist_env.predictors.gcn.model.Branch` on ``[r_i, z]`` for every entity
    i: ``W2 relu(W1r r_i + W1z z + b1)``, the first layer split by its inputs so that ``z``'s
    share is computed once per frame instead of once per entity (the same function)."""

    def __init__(self, entity_dim: int, z_dim: int, hidden: int) -> None:
        super().__init__()
        self.fc_entity = nn.Linear(entity_dim, hidden)
        self.fc_z = nn.Linear(z_dim, hidden, bias=False)
        self.fc2 = nn.Linear(hidden, 1)

    def forward(self, entities: torch.Tensor, z: torch.Tensor) -> torch.Tensor:
        """(..., N, R), (..., Z) -> (..., N) logits."""
        hidden = torch.relu(self.fc_entity(entities) + self.fc_z(z).unsqueeze(-2))
        return self.fc2(hidden).squeeze(-1)


def _masked_softmax(scores: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """Softmax over the last axis where ``mask`` holds; all zeros in a row without any."""
    weights = torch.softmax(scores.masked_fill(~mask, -math.inf), dim=-1)
    return torch.where(mask.any(dim=-1, keepdim=True), weights, torch.zeros_like(weights))


class TwoLevelRecurrence(nn.Module):
    """Steps 4-5 for one direction: frame-level cells with messages, a gated segment level."""

    def __init__(self, entity_dim: int, hidden: int, segment_dim: int, message_dim: int) -> None:
        super().__init__()
        self.hidden, self.segment_dim = hidden, segment_dim
        self.query = nn.Linear(hidden, message_dim)
        self.key = nn.Linear(hidden, message_dim)
        self.value = nn.Linear(hidden, message_dim)
        self.to_objects = nn.Linear(hidden, message_dim)
        self.scale = 1.0 / math.sqrt(message_dim)
        self.human_cell = nn.GRUCell(entity_dim + message_dim, hidden)
        self.object_cell = nn.GRUCell(entity_dim + message_dim, hidden)
        self.boundary = nn.Linear(hidden + segment_dim, 1)
        self.segment_cell = nn.GRUCell(hidden, segment_dim)

    def initial_state(self, batch: int, n_entities: int, like: torch.Tensor) -> State:
        return (
            like.new_zeros((batch, n_entities, self.hidden)),
            like.new_zeros((batch, n_entities, self.segment_dim)),
        )

    def step(self, entities: torch.Tensor, present: torch.Tensor, state: State) -> tuple[State, torch.Tensor]:
        """One frame: (B, E, F) features, (B, E) presence, the state -> (new state, (B,)
        boundary logit)."""
        h, s = state
        human, objects, seen = h[:, 0], h[:, 1:], present[:, 1:]
        attention = _masked_softmax(
            (self.query(human).unsqueeze(1) * self.key(objects)).sum(-1) * self.scale, seen
        )
        to_human = (attention.unsqueeze(-1) * self.value(objects)).sum(1)
        to_objects = self.to_objects(human).unsqueeze(1).expand(-1, objects.shape[1], -1)
        new_human = self.human_cell(torch.cat([entities[:, 0], to_human], dim=-1), human)
        new_objects = self.object_cell(
            torch.cat([entities[:, 1:], to_objects], dim=-1).flatten(0, 1), objects.flatten(0, 1)
        ).view_as(objects)
        new_objects = torch.where(seen.unsqueeze(-1), new_objects, objects)
        h = torch.cat([new_human.unsqueeze(1), new_objects], dim=1)
        boundary = self.boundary(torch.cat([h[:, 0], s[:, 0]], dim=-1)).squeeze(-1)
        candidate = self.segment_cell(h.flatten(0, 1), s.flatten(0, 1)).view_as(s)
        s = s + torch.sigmoid(boundary)[:, None, None] * (candidate - s)
        return (h, s), boundary

    def forward(
        self, entities: torch.Tensor, present: torch.Tensor, state: State | None = None
    ) -> tuple[torch.Tensor, torch.Tensor, State]:
        """(B, T, E, F), (B, T, E) -> ((B, T, E, H + S) states [h, s], (B, T) boundary logits,
        the final state)."""
        b, t, e, _ = entities.shape
        if state is None:
            state = self.initial_state(b, e, entities)
        states, boundaries = [], []
        for i in range(t):
            state, boundary = self.step(entities[:, i], present[:, i], state)
            states.append(torch.cat(state, dim=-1))
            boundaries.append(boundary)
        return torch.stack(states, dim=1), torch.stack(boundaries, dim=1), state


class EntityReadOut(nn.Module):
    """Step 6: the output branches on the entities' (B, T, E, R) states."""

    def __init__(self, state_dim: int, head_dim: int, n_objects: int) -> None:
        super().__init__()
        z_dim = 2 * state_dim
        self.pool = nn.Linear(state_dim, 1)
        self.branches = nn.ModuleDict(
            {
                "current_action": Branch(z_dim, head_dim, N_ACTIONS),
                "next_action": Branch(z_dim, head_dim, N_ACTIONS),
                "current_object": PairBranch(state_dim, z_dim, head_dim),
                "next_object": PairBranch(state_dim, z_dim, head_dim),
                "current_none": Branch(z_dim, head_dim, 1),
                "next_none": Branch(z_dim, head_dim, 1),
                "horizon": Branch(z_dim, head_dim, 1),
            }
        )
        self.n_objects = n_objects
        with torch.random.fork_rng(devices=[]):  # as model.py: the trunk's weights do not depend on it
            torch.manual_seed(torch.initial_seed() + 1)
            self.needs = Branch(z_dim, head_dim, N_NEED_OBJECTS * N_NEED_HORIZONS)

    def forward(self, states: torch.Tensor, present: torch.Tensor) -> dict[str, torch.Tensor]:
        human, objects, seen = states[..., 0, :], states[..., 1:, :], present[..., 1:]
        weights = _masked_softmax(self.pool(objects).squeeze(-1), seen)
        z = torch.cat([human, (weights.unsqueeze(-1) * objects).sum(-2)], dim=-1)
        out = {
            "current_action": self.branches["current_action"](z),
            "next_action": self.branches["next_action"](z),
            "horizon": self.branches["horizon"](z).squeeze(-1),
        }
        for when in ("current", "next"):
            per_object = self.branches[f"{when}_object"](objects, z)
            out[f"{when}_object"] = torch.cat([per_object, self.branches[f"{when}_none"](z)], dim=-1)
        raw = self.needs(z.detach()).unflatten(-1, (N_NEED_OBJECTS, N_NEED_HORIZONS))
        steps = torch.nn.functional.softplus(raw[..., 1:])
        out["needs"] = torch.cat([raw[..., :1], raw[..., :1] + torch.cumsum(steps, dim=-1)], dim=-1)
        return out


def _reverse_within(x: torch.Tensor, lengths: torch.Tensor | None) -> torch.Tensor:
    """Each sequence of (B, T, ...) reversed within its own length (padding stays after it)."""
    t = x.shape[1]
    if lengths is None:
        return x.flip(1)
    steps = torch.arange(t, device=x.device).unsqueeze(0)
    last = lengths.to(x.device).unsqueeze(1) - 1
    index = torch.where(steps <= last, last - steps, steps)
    return torch.gather(x, 1, index.view(*index.shape, *([1] * (x.dim() - 2))).expand_as(x))


class TwoLevelGCN(nn.Module):
    """The whole two-level network; see the module docstring for each step and its shapes.

    ``forward`` returns the four heads' logits (``current_object`` / ``next_object``: (B, T, O + 1),
    the objects in ``OBJECTS`` order then ``none``), ``"horizon"`` (B, T), ``"needs"`` (B, T, K, J)
    and ``"boundary"`` (B, T) -- the logit that a segment starts at the frame -- plus the state.
    """

    def __init__(
        self,
        n_human_nodes: int,
        n_objects: int,
        in_channels: int,
        embed_dim: int = 16,
        adjacency_dim: int = 8,
        gcn_dim: int = 16,
        gcn_layers: int = 1,
        entity_dim: int = 32,
        hidden: int = 64,
        segment_dim: int = 32,
        message_dim: int = 16,
        head_dim: int = 64,
        dropout: float = 0.2,
        bidirectional: bool = False,
        visual_dim: int = 0,
    ) -> None:
        super().__init__()
        self.n_objects, self.bidirectional = n_objects, bidirectional
        self.embedding, self.adjacency, self.gcn = geometry_level(
            in_channels, embed_dim, adjacency_dim, gcn_dim, gcn_layers
        )
        self.entities = EntityFeatures(n_human_nodes, n_objects, gcn_dim, entity_dim, visual_dim=visual_dim)
        self.entity_graph = EntityGraph(entity_dim, adjacency_dim)
        self.dropout = nn.Dropout(dropout)
        self.forward_recurrence = TwoLevelRecurrence(entity_dim, hidden, segment_dim, message_dim)
        self.backward_recurrence = (
            TwoLevelRecurrence(entity_dim, hidden, segment_dim, message_dim) if bidirectional else None
        )
        state_dim = (hidden + segment_dim) * (2 if bidirectional else 1)
        self.readout = EntityReadOut(state_dim, head_dim, n_objects)
        self.needs = self.readout.needs
        # last, so that without it every other weight starts as it does
        self.crop_encoder = CropEncoder(visual_dim) if visual_dim > 0 else None

    def trunk_parameters(self) -> list[nn.Parameter]:
        """Every parameter but the need head's (they are clipped apart in training)."""
        need = {id(p) for p in self.needs.parameters()}
        return [p for p in self.parameters() if id(p) not in need]

    def crop_features(self, crops: tuple[torch.Tensor, torch.Tensor]) -> torch.Tensor:
        """(B, T, E, V) the visual stream's features of the crop set each frame holds (crop sets
        and their (B, T) index, see :func:`held_crop_features`); for a network with a visual stream."""
        if self.crop_encoder is None:
            raise ValueError("this network has no visual stream (visual=False)")
        return held_crop_features(self.crop_encoder, *crops)

    def encode_entities(
        self,
        nodes: torch.Tensor,
        crops: tuple[torch.Tensor, torch.Tensor] | None = None,
        visual: torch.Tensor | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """(B, T, D, C) [+ crop sets and their (B, T) index, see :func:`held_crop_features`, or
        their (B, T, E, V) features from :meth:`crop_features`] -> ((B, T, E, F) entity features
        after the fusion level, (B, T, E) presence)."""
        corners_seen = nodes[..., self.entities.n_human_nodes :, PRESENT_CHANNEL] > 0.5
        objects_seen = corners_seen.unflatten(-1, (self.n_objects, 2)).all(dim=-1)
        present = torch.cat([torch.ones_like(objects_seen[..., :1]), objects_seen], dim=-1)
        m, _ = run_geometry_level(self.embedding, self.adjacency, self.gcn, nodes)
        if self.crop_encoder is None:
            visual = None
        elif visual is None:
            if crops is None:
                raise ValueError("this network has a visual stream: pass the frames' crops")
            visual = self.crop_features(crops)
        return self.dropout(self.entity_graph(self.entities(m, visual), present)), present

    def forward(
        self,
        nodes: torch.Tensor,
        state: State | None = None,
        lengths: torch.Tensor | None = None,
        crops: tuple[torch.Tensor, torch.Tensor] | None = None,
        visual: torch.Tensor | None = None,
    ) -> tuple[dict[str, torch.Tensor], State]:
        """(B, T, D, C) node features -> (outputs, the forward direction's final state).

        ``state`` continues a sequence (causal use); ``lengths`` (B,) the valid frames of a
        padded batch (the backward direction starts at each sequence's own end); ``crops`` the
        visual stream's input (``(crop sets, crop index)``, see :func:`held_crop_features`), or
        ``visual`` its features already computed (:meth:`crop_features`: online, once per set)."""
        entities, present = self.encode_entities(nodes, crops, visual)
        states, boundary, state = self.forward_recurrence(entities, present, state)
        if self.backward_recurrence is not None:
            back, _, _ = self.backward_recurrence(
                _reverse_within(entities, lengths), _reverse_within(present, lengths)
            )
            states = torch.cat([states, _reverse_within(back, lengths)], dim=-1)
        outputs = self.readout(states, present)
        outputs["boundary"] = boundary
        return outputs, state
