"""The ``gcn`` predictor: the second paper's modified 2G-GCN, trained and run like the paper.

Inputs are the geometric node features of ``features.py`` (2D skeleton joints and object box
corners from the observer camera, positions and velocities); the network is ``model.py``
(Eqs. 1-5) or ``two_level.py`` (the two-level 2G-GCN); the targets are ``targets.py`` (current
tuple, next tuple by the label shift); the training loop and its losses are ``training.py``; the
options and their checks ``options.py``; the frames' arrays and crops ``inputs.py``; the read-out
``readout.py``.

Training (``fit``): one subject of the training subjects (``validation_subjects``, drawn with
``seed``) is held out for early stopping -- never a test subject, the benchmark hands ``fit``
the training folds only. Adam (``learning_rate``, ``weight_decay``) on random crops of
``crop_s`` seconds (``batch_size`` per step), up to ``epochs`` passes over the training frames;
after each epoch the loss on the held-out subject's whole episodes is computed and the weights
with the lowest one are kept; training stops after ``patience`` epochs without improvement.
The loss is the paper's Eq. 8 -- binary cross-entropy between the softmax outputs and the one-hot
targets, averaged over classes and frames -- for each of the four branches (current action and
object: detection; next action and object: prediction, the last segment masked), plus
``horizon_weight`` times a smooth-L1 loss on log1p of the seconds until the next segment starts
(our addition: it gives ``Prediction.horizon_s``, which the robot and the 500 ms protocol use).
Seeded: the same ``seed`` and data give the same weights on the CPU, bit for bit.

Read-out: the action and object distributions are combined into tuples, ``p(a) p(o)`` over the
labels seen in training (so the output is always a label of the vocabulary); ``current`` is the
best tuple, ``next`` the best tuple other than ``current`` (a segment is never followed by
itself), its share of the remaining mass the confidence; the horizon head gives ``horizon_s``.
``smoothing`` < 1 applies a causal exponential moving average to the four distributions first.

``temporal="causal"`` (default): a one-directional GRU. ``observe`` runs one frame through the
network and carries the GRU state to the next frame, so a prediction uses past frames only.
``temporal="bidirectional"``: 2G-GCN's bidirectional GRU; the predictor is then ``offline`` --
``observe`` refuses, ``predict_sequence`` takes a whole episode and the benchmark labels its
results "offline, non-causal" (the paper's evaluation is offline).

Checkpoints: ``<path>.safetensors`` (network weights, feature statistics, label mask, training
history) and ``<path>.json`` (configuration, vocabulary, version); no pickle. Runs on CUDA when
``device="auto"`` finds one (or ``device="cuda"``), otherwise on the CPU.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np
import torch

from hoi_assist_env.data.episode import Episode
from hoi_assist_env.perception.frame import Frame
from hoi_assist_env.predictors.base import BasePredictor, Prediction
from hoi_assist_env.predictors.gcn import training
from hoi_assist_env.predictors.gcn.features import (
    N_CHANNELS,
    N_HUMAN_NODES_WITH_BOX,
    N_NODES,
    N_NODES_WITH_BOX,
    FeatureScaler,
    node_features,
    node_positions,
)
from hoi_assist_env.predictors.gcn.inputs import episode_crops, frame_arrays, frames_crops, one_crop_set
from hoi_assist_env.predictors.gcn.model import HEADS, GeometricGCN
from hoi_assist_env.predictors.gcn.options import checked_options, resolve_device
from hoi_assist_env.predictors.gcn.readout import decode, distributions, smooth
from hoi_assist_env.predictors.gcn.two_level import TwoLevelGCN
from hoi_assist_env.vocabulary import LABELS, OBJECTS

N_LABELS = len(LABELS)


class GCNPredictor(BasePredictor):
    """See the module docstring; every option is a constructor argument (JSON-ready)."""

    name = "gcn"
    learns = True
    forecasts_needs = True
    checkpoint_format = "safetensors"

    def __init__(
        self,
        commit_threshold: float = 0.5,
        temporal: str = "causal",
        variant: str = "geometric_gru",
        training: str | None = None,
        embed_dim: int = 16,
        adjacency_dim: int = 8,
        gcn_dim: int = 16,
        gcn_layers: int = 1,
        frame_dim: int = 128,
        hidden: int = 64,
        head_dim: int = 64,
        entity_dim: int = 32,
        segment_dim: int = 32,
        message_dim: int = 16,
        visual: bool = False,
        visual_dim: int = 16,
        dropout: float = 0.2,
        epochs: int = 40,
        patience: int = 10,
        learning_rate: float = 3e-3,
        weight_decay: float = 1e-4,
        batch_size: int = 16,
        crop_s: float = 4.0,
        validation_subjects: int = 1,
        horizon_weight: float = 0.1,
        need_weight: float = 1.0,
        segmentation_weight: float = 1.0,
        augment_scale: float = 0.1,
        augment_shift: float = 0.03,
        smoothing: float = 0.3,
        image_size: tuple[int, int] = (640, 480),
        seed: int = 0,
        device: str = "auto",
        threads: int = 1,
        progress: bool = True,
    ) -> None:
        super().__init__(commit_threshold)
        arguments = dict(locals())  # every constructor argument but commit_threshold is an option
        for name in ("self", "commit_threshold", "__class__"):
            arguments.pop(name, None)
        self.options = checked_options(arguments)
        self.device = resolve_device(self.options["device"])
        self.offline = self.options["temporal"] == "bidirectional"
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(self.options["seed"])
            self.model = self._build_model()
            #: the current-tuple network when detection is trained apart, else None
            self.detector: torch.nn.Module | None = (
                self._build_model() if self.options["training"] == "separate" else None
            )
        self.scaler = FeatureScaler(N_NODES_WITH_BOX if self.reads_human_box else N_NODES)
        self.label_mask = np.ones(N_LABELS, dtype=bool)
        self.history: dict = {"train_loss": [], "validation_loss": [], "best_epoch": -1, "validation": []}
        self.train_time_s = 0.0
        self.fitted = False
        self.reset()

    def config(self) -> dict:
        return {**super().config(), **self.options}

    @classmethod
    def upgraded_config(cls, config: dict) -> dict:
        """A checkpoint written before the ``variant`` option holds the light model, jointly trained."""
        if "variant" in config:
            return config
        return {**config, "variant": "geometric_gru", "training": "joint"}

    def _build_model(self) -> torch.nn.Module:
        o = self.options
        shared = {
            key: o[key]
            for key in (
                "embed_dim",
                "adjacency_dim",
                "gcn_dim",
                "gcn_layers",
                "hidden",
                "head_dim",
                "dropout",
            )
        }
        if o["variant"] == "2g_gcn":
            return TwoLevelGCN(
                N_HUMAN_NODES_WITH_BOX,
                len(OBJECTS),
                N_CHANNELS,
                entity_dim=o["entity_dim"],
                segment_dim=o["segment_dim"],
                message_dim=o["message_dim"],
                bidirectional=self.offline,
                visual_dim=o["visual_dim"] if o["visual"] else 0,
                **shared,
            ).to(self.device)
        return GeometricGCN(
            N_NODES, N_CHANNELS, frame_dim=o["frame_dim"], bidirectional=self.offline, **shared
        ).to(self.device)

    # ------------------------------------------------------------------ features
    @property
    def reads_human_box(self) -> bool:
        """Whether the network has the human's box nodes (the two-level variant)."""
        return self.options["variant"] == "2g_gcn"

    def _positions(self, skeleton_2d, object_boxes, object_visible, human_box) -> np.ndarray:
        """(T, D, 2) normalised node positions (``features.node_positions``) for this variant."""
        if not self.reads_human_box:
            human_box = None
        elif human_box is None:
            raise ValueError(
                "the gcn variant '2g_gcn' reads the human's box (Frame.human_box, a dataset's "
                "human_box array), which these frames lack: they were recorded before it existed; "
                "record the dataset again with this version (hoi-assist dataset ...) or use "
                "variant='geometric_gru'"
            )
        return node_positions(
            skeleton_2d, object_boxes, object_visible, tuple(self.options["image_size"]), human_box
        )

    def _raw_features(self, skeleton_2d, object_boxes, object_visible, human_box=None) -> np.ndarray:
        return node_features(self._positions(skeleton_2d, object_boxes, object_visible, human_box))

    def _episode_raw(self, episode: Episode) -> np.ndarray:
        return self._raw_features(
            episode.skeleton_2d, episode.object_boxes, episode.object_visible, episode.human_box
        )

    def episode_features(self, episode: Episode) -> np.ndarray:
        """(T, D, C) standardised node features of a recorded episode (after ``fit``)."""
        return self.scaler(self._episode_raw(episode))

    @property
    def uses_visual(self) -> bool:
        """Whether the network reads the entities' crops of the observer image (``visual=True``)."""
        return self.options["visual"]

    # ------------------------------------------------------------------ training
    def fit(self, episodes: Sequence[Episode]) -> None:
        """Train on ``episodes`` (see the module docstring); one subject is held out for early stopping."""
        episodes = list(episodes)
        if not episodes:
            raise ValueError("gcn needs training episodes")
        start_time = time.perf_counter()
        o = self.options
        train_idx, val_idx, held = training.split_subjects(episodes, o["validation_subjects"], o["seed"])
        raws = [self._episode_raw(e) for e in episodes]
        self.scaler.fit([raws[i] for i in train_idx])
        seen = np.unique(np.concatenate([e.labels for e in episodes]))
        self.label_mask = np.zeros(N_LABELS, dtype=bool)
        self.label_mask[seen[seen >= 0]] = True
        targets = [training.target_tensors(e) for e in episodes]
        visual = [episode_crops(e) for e in episodes] if o["visual"] else [None] * len(episodes)
        for target, crops in zip(targets, visual):
            if crops is not None:
                target["crop_index"] = crops[1][0]
        crop_sets = [None if crops is None else crops[0][0] for crops in visual]
        train = [(torch.from_numpy(raws[i].astype(np.float32)), targets[i], crop_sets[i]) for i in train_idx]
        val = [(torch.from_numpy(self.scaler(raws[i])), targets[i], crop_sets[i]) for i in val_idx]
        objectives = self._objectives()
        self.model, history = training.train_network(
            self._build_model, train, val, self.scaler, o, self.device, held, objectives[0], o["seed"]
        )
        if self.detector is not None:
            self.detector, detector_history = training.train_network(
                self._build_model, train, val, self.scaler, o, self.device, held, objectives[1], o["seed"] + 1
            )
            history = {**history, "detector": detector_history}
        self.history = history
        self.train_time_s = time.perf_counter() - start_time
        self.fitted = True
        self.reset()

    def _objectives(self) -> tuple[training.Objective, training.Objective | None]:
        """What the main network and the detector (None when trained jointly) are trained on."""
        o = self.options
        segmentation = o["segmentation_weight"] if o["variant"] == "2g_gcn" else 0.0
        if o["training"] == "joint":
            return training.Objective(HEADS, o["horizon_weight"], o["need_weight"], segmentation), None
        return (
            training.Objective(HEADS[2:], o["horizon_weight"], o["need_weight"], segmentation),
            training.Objective(HEADS[:2], 0.0, 0.0, segmentation),
        )

    def _run_networks(
        self, x: torch.Tensor, state=None, crops=None, visual=None
    ) -> tuple[dict[str, torch.Tensor], object]:
        """The network(s) on (1, T, D, C) features (and the visual stream's ``crops``, see
        ``two_level.held_crop_features``, or ``visual``, their features per network, main and
        detector): their outputs (the detector's current-tuple branches in place of the main
        network's when detection is trained apart) and the state that continues the sequence (the
        detector's paired with the main one's)."""
        main_visual, detector_visual = (None, None) if visual is None else visual
        if crops is not None:
            crops = tuple(c.to(self.device) for c in crops)

        def run(network, s, v):
            if isinstance(network, TwoLevelGCN):
                return network(x, s, None, crops, visual=v)
            return network(x, s)

        if self.detector is None:
            return run(self.model, state, main_visual)
        main_state, detector_state = (None, None) if state is None else state
        outputs, main_state = run(self.model, main_state, main_visual)
        detected, detector_state = run(self.detector, detector_state, detector_visual)
        outputs = {
            **outputs,
            "current_action": detected["current_action"],
            "current_object": detected["current_object"],
        }
        return outputs, (main_state, detector_state)

    # ------------------------------------------------------------------ online / offline
    def reset(self) -> None:
        super().reset()
        self._hidden: object = None  # the network state(s) carried from frame to frame
        self._previous: np.ndarray | None = None
        self._ema: dict[str, np.ndarray] = {}
        self._held_visual: tuple | None = None  # the last crop set's features per network

    def _require_fitted(self) -> None:
        if not self.fitted:
            raise RuntimeError("the gcn predictor is not trained: call fit() or load a checkpoint first")

    def _observe(self, frame: Frame) -> Prediction:
        self._require_fitted()
        if self.offline:
            raise RuntimeError(
                "this gcn predictor is bidirectional (temporal='bidirectional'): it needs the whole "
                "sequence, so use predict_sequence(); for online use train temporal='causal'"
            )
        positions = self._positions(
            frame.skeleton_2d[None],
            frame.object_boxes[None],
            frame.object_visible[None],
            None if frame.human_box is None else frame.human_box[None],
        )
        raw = node_features(positions, self._previous)
        self._previous = positions[0]
        x = torch.from_numpy(self.scaler(raw)).to(self.device)[None]
        with torch.inference_mode(), training.torch_threads(self.options["threads"]):
            outputs, self._hidden = self._run_networks(x, self._hidden, visual=self._online_visual(frame))
            probs = distributions(outputs)
            horizon = outputs["horizon"][0].double().cpu().numpy()
        return decode(smooth(probs, self._ema, self.options["smoothing"]), horizon, self.label_mask)[0]

    def _online_visual(self, frame: Frame) -> tuple | None:
        """The visual stream's (1, 1, E, V) features per network (main, detector) for one frame:
        those of the last crop set seen up to it, embedded once when it arrives (zeros before any)."""
        if not self.uses_visual:
            return None
        if frame.visual_crops is None and self._held_visual is not None:
            return self._held_visual
        crops = one_crop_set(frame.visual_crops, self.device)
        self._held_visual = tuple(
            None if network is None else network.crop_features(crops)
            for network in (self.model, self.detector)
        )
        return self._held_visual

    def predict_sequence(self, frames: Sequence[Frame]) -> list[Prediction]:
        """Predictions for a whole episode at once (both variants; the causal one equals ``observe``)."""
        self._require_fitted()
        frames = list(frames)
        if any(f.truth is not None for f in frames):
            raise ValueError("predictors must not see ground truth: pass frame.without_truth()")
        self.reset()
        if not frames:
            return []
        frames = [self._missed(f) for f in frames]
        raw = self._raw_features(*frame_arrays(frames))
        x = torch.from_numpy(self.scaler(raw)).to(self.device)[None]
        crops = frames_crops(frames) if self.uses_visual else None
        with torch.inference_mode(), training.torch_threads(self.options["threads"]):
            outputs, _ = self._run_networks(x, None, crops)
            probs = distributions(outputs)
            horizon = outputs["horizon"][0].double().cpu().numpy()
        return decode(smooth(probs, self._ema, self.options["smoothing"]), horizon, self.label_mask)

    def outputs(self, episode: Episode) -> dict[str, np.ndarray]:
        """Raw per-frame network outputs for a recorded episode (logits and log1p horizon), (T, ...)."""
        self._require_fitted()
        x = torch.from_numpy(self.episode_features(episode)).to(self.device)[None]
        crops = episode_crops(episode) if self.uses_visual else None
        with torch.inference_mode(), training.torch_threads(self.options["threads"]):
            outputs, _ = self._run_networks(x, None, crops)
        return {k: v[0].cpu().numpy() for k, v in outputs.items()}

    # ------------------------------------------------------------------ checkpoints
    def _state(self) -> dict[str, np.ndarray]:
        self._require_fitted()
        arrays = {f"model.{k}": v.detach().cpu().numpy() for k, v in self.model.state_dict().items()}
        if self.detector is not None:
            arrays.update(
                {f"detector.{k}": v.detach().cpu().numpy() for k, v in self.detector.state_dict().items()}
            )
        arrays.update(
            {
                "scaler.mean": self.scaler.mean,
                "scaler.std": self.scaler.std,
                "label_mask": self.label_mask.astype(np.uint8),
                "history.train_loss": np.asarray(self.history["train_loss"], dtype=np.float64),
                "history.validation_loss": np.asarray(self.history["validation_loss"], dtype=np.float64),
                "history.best_epoch": np.array([self.history["best_epoch"]], dtype=np.int64),
                "history.validation": np.asarray(self.history["validation"], dtype=np.int64).reshape(-1),
                "train_time_s": np.array([self.train_time_s]),
            }
        )
        if "detector" in self.history:
            d = self.history["detector"]
            arrays["history.detector.train_loss"] = np.asarray(d["train_loss"], dtype=np.float64)
            arrays["history.detector.validation_loss"] = np.asarray(d["validation_loss"], dtype=np.float64)
            arrays["history.detector.best_epoch"] = np.array([d["best_epoch"]], dtype=np.int64)
        return arrays

    def _restore(self, arrays: dict[str, np.ndarray]) -> None:
        from hoi_assist_env.predictors.checkpoint import CheckpointError

        for prefix, network in (("model.", self.model), ("detector.", self.detector)):
            if network is None:
                continue
            state = {
                k[len(prefix) :]: torch.from_numpy(np.array(v))
                for k, v in arrays.items()
                if k.startswith(prefix)
            }
            missing = sorted(set(network.state_dict()) - set(state))
            if missing:
                raise CheckpointError(
                    f"this gcn checkpoint lacks the weights {prefix}{missing[0]}"
                    f"{f' and {len(missing) - 1} more' if len(missing) > 1 else ''}: it was written by an "
                    "older version of the predictor (before the need head) or for another variant; train "
                    "it again (hoi-assist benchmark prediction or fit) and save"
                )
            network.load_state_dict(state)
            network.eval()
        self.scaler.mean = np.asarray(arrays["scaler.mean"], dtype=np.float64)
        self.scaler.std = np.asarray(arrays["scaler.std"], dtype=np.float64)
        self.label_mask = np.asarray(arrays["label_mask"]).astype(bool)
        self.history = {
            "train_loss": [float(v) for v in arrays["history.train_loss"]],
            "validation_loss": [float(v) for v in arrays["history.validation_loss"]],
            "best_epoch": int(arrays["history.best_epoch"][0]),
            "validation": [int(v) for v in arrays["history.validation"]],
        }
        if self.detector is not None:
            self.history["detector"] = {
                "train_loss": [float(v) for v in arrays["history.detector.train_loss"]],
                "validation_loss": [float(v) for v in arrays["history.detector.validation_loss"]],
                "best_epoch": int(arrays["history.detector.best_epoch"][0]),
                "validation": self.history["validation"],
            }
        self.train_time_s = float(arrays["train_time_s"][0])
        self.fitted = True
        self.reset()
