"""The assistance benchmark's rows and episodes: which policies run, how learners are trained.

A *row* is one policy run on every episode: a registered predictor driven by
:class:`~hoi_assist_env.envs.policy.PredictorPolicy`, or a policy that is not a predictor
(:data:`~hoi_assist_env.envs.policies.POLICIES`: the blind ``fetch_all``; ``ppo``, a trained
agent played from its checkpoint). Every run includes the blind
baselines :data:`BASELINES` (``reactive``, ``fetch_all``, ``prior``), so that every row has its
paired difference against them. Episode ``i`` is subject ``1 + i % 6`` reset with seed
``seed + i`` -- the same for every row (paired).

A learning predictor without a checkpoint is fitted once, on the fly, on freshly generated
episodes of the benchmark's scenario (``train_episodes_per_subject`` per subject, dataset seed
``train_seed``: never one of the evaluation episodes), and saved; every episode, in whichever
process, loads that checkpoint (:class:`RowSpec` carries its bytes), so one process or many give
the same results.
"""

from __future__ import annotations

import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from hoi_assist_env.envs.config import AssistConfig
from hoi_assist_env.envs.hoi_assist import CONTROL_DT_S, HOIAssistEnv
from hoi_assist_env.envs.policies import POLICIES, is_policy, needs_checkpoint, policy_class
from hoi_assist_env.envs.policy import PredictorPolicy
from hoi_assist_env.predictors.registry import (
    available_predictors,
    labelled_base,
    make_predictor,
    predictor_class,
)
from hoi_assist_env.vocabulary import label_name

N_SUBJECTS = 6
#: The blind and non-anticipating baselines every row is compared with (paired).
BASELINES: tuple[str, ...] = ("reactive", "fetch_all", "prior")


@dataclass(frozen=True)
class RowSpec:
    """Everything a process needs to rebuild one row's policy.

    Attributes:
        name: the row's name: a predictor's or a policy's, or a labelled one (``NAME-LABEL``).
        kind: ``"predictor"`` or ``"policy"``.
        config: predictor options (``make_predictor(row_predictor(name), **config)``); policy options.
        checkpoint: a saved predictor, file name -> bytes (the arrays and their ``.json``); None
            for one that does not learn.
        training: how it was trained (JSON-ready, for ``results.json``).
    """

    name: str
    kind: str
    config: dict = field(default_factory=dict)
    checkpoint: dict[str, bytes] | None = None
    training: dict = field(default_factory=dict)


def episode_subject(index: int) -> int:
    """The subject of benchmark episode ``index``."""
    return 1 + index % N_SUBJECTS


def row_predictor(row: str) -> str:
    """The predictor a predictor row runs: the row's name, or ``NAME`` for a labelled row
    ``NAME-LABEL`` -- the same predictor under options of its own, e.g. ``gwr-next_links`` with
    ``--config '{"gwr-next_links": {"need_readout": "next_links"}}'`` beside the default ``gwr``
    on the same episodes. Unknown names raise ``ValueError`` listing the valid ones."""
    known = available_predictors()
    base = row if row in known else labelled_base(row)
    if base in known:
        return base
    raise ValueError(
        f"unknown predictor {row!r}; available predictors: {known} "
        "(a row may carry a label: NAME-LABEL, e.g. gwr-next_links)"
    )


def row_names(predictors: Sequence[str] = (), policies: Sequence[str] = ()) -> list[str]:
    """The rows of a run, in table order, with :data:`BASELINES` added.

    No predictor and no policy: every registered predictor and every policy that needs no
    checkpoint. Unknown names raise ``ValueError`` listing the valid ones.
    """
    known_predictors, known_policies = available_predictors(), sorted(POLICIES)
    for name in predictors:
        row_predictor(name)
    for name in policies:
        if not is_policy(name):
            raise ValueError(
                f"unknown policy {name!r}; available policies: {known_policies} "
                "(a trained agent's row may carry a label: ppo-LABEL)"
            )
    if not (predictors or policies):
        policies = [p for p in known_policies if not needs_checkpoint(p)]
        predictors = known_predictors
    names = [*predictors, *policies]
    return table_order([*names, *BASELINES])


def table_order(names: Sequence[str]) -> list[str]:
    """``names`` without repeats in table order: the oracle, the methods, the baselines, random."""
    order = {"oracle": 0, **{b: 2 + i for i, b in enumerate(BASELINES)}, "random": 2 + len(BASELINES)}
    return sorted(dict.fromkeys(names), key=lambda n: (order.get(n, 1), n))


def training_episodes(
    config: AssistConfig, episodes_per_subject: int, seed: int, progress: bool = True
) -> list:
    """Freshly recorded episodes of ``config``'s scenario and activity set, per subject."""
    from hoi_assist_env.data.record import record_episode

    episodes = []
    total = N_SUBJECTS * episodes_per_subject
    with tqdm(total=total, desc="training episodes", unit="ep", disable=not progress) as bar:
        for subject in range(1, N_SUBJECTS + 1):
            for index in range(episodes_per_subject):
                episodes.append(
                    record_episode(
                        subject, index, seed, activity_set=config.activity_set, scenario=config.scenario
                    )
                )
                bar.update()
    return episodes


def _checkpoint_bytes(model) -> dict[str, bytes]:
    with tempfile.TemporaryDirectory() as tmp:
        model.save(Path(tmp) / model.name)
        return {p.name: p.read_bytes() for p in sorted(Path(tmp).iterdir())}


def check_count(value, name: str) -> int:
    """``value`` as a positive integer count, or ``ValueError`` naming ``name``."""
    if (
        isinstance(value, bool)
        or not isinstance(value, (int, float, np.integer, np.floating))
        or int(value) != value
    ):
        raise ValueError(f"{name} must be an integer, got {value!r}")
    if value < 1:
        raise ValueError(f"{name} must be >= 1, got {value}")
    return int(value)


def check_rows(
    names: Sequence[str],
    checkpoints: dict[str, str | Path] | None = None,
    options: dict[str, dict] | None = None,
    config: AssistConfig | None = None,
) -> None:
    """Refuse (``ValueError``) rows that cannot be built, before any training: a checkpoint or
    options for a name that is not a row, a checkpoint for a policy that takes none (or none for
    one that needs it: ``ppo``), options a row refuses, a checkpoint that does not load, a
    trained agent that did not learn on ``config``'s scenario and activity set."""
    checkpoints, options = dict(checkpoints or {}), dict(options or {})
    for name in [*checkpoints, *options]:
        if name not in names:
            raise ValueError(f"a checkpoint or options given for {name!r}, which is not a row: {list(names)}")
    for name in names:
        if is_policy(name):
            if needs_checkpoint(name):
                if name not in checkpoints:
                    raise ValueError(
                        f"policy {name!r} plays a trained agent: give its checkpoint "
                        f"(--checkpoint {name}=DIR, a folder written by benchmarks/train_ppo.py)"
                    )
                policy = policy_class(name)(checkpoints[name], **options.get(name, {}))  # loads, validates
                if config is not None:
                    policy.check_env_config(config.scenario, config.activity_set)
            elif name in checkpoints:
                raise ValueError(f"{name} is a policy, not a predictor: it takes no checkpoint")
            else:
                policy_class(name)(**options.get(name, {}))  # validates the options
            continue
        model = make_predictor(row_predictor(name), **options.get(name, {}))
        if name in checkpoints:
            model.load(checkpoints[name])


def prepare_rows(
    names: Sequence[str],
    config: AssistConfig,
    checkpoints: dict[str, str | Path] | None = None,
    options: dict[str, dict] | None = None,
    train_episodes_per_subject: int = 1,
    train_seed: int = 1000,
    progress: bool = True,
) -> list[RowSpec]:
    """Build each row: load checkpoints, fit the learners without one (one shared training set).

    ``checkpoints``: row name -> checkpoint file; ``options``: row name -> predictor options.
    """
    n_train = check_count(train_episodes_per_subject, "train_episodes_per_subject")
    check_rows(names, checkpoints, options, config)  # every row's options and checkpoint before any fit
    checkpoints, options = dict(checkpoints or {}), dict(options or {})
    shared: list | None = None
    generate_s = 0.0
    rows = []
    for name in names:
        if is_policy(name):
            rows.append(_policy_row(name, config, checkpoints.get(name), options.get(name, {})))
            continue
        model = make_predictor(row_predictor(name), **options.get(name, {}))
        if name in checkpoints:
            model.load(checkpoints[name])
            training = {"source": f"checkpoint {checkpoints[name]}"}
        elif model.learns:
            if shared is None:
                start = time.perf_counter()
                shared = training_episodes(config, n_train, train_seed, progress)
                generate_s = time.perf_counter() - start
            start = time.perf_counter()
            model.fit(shared)
            training = {
                "source": "fitted on the fly",
                "episodes": len(shared),
                "dataset_seed": int(train_seed),
                "scenario": config.scenario,
                "frames": int(sum(e.n_frames for e in shared)),
                "generate_s": round(generate_s, 2),
                "fit_s": round(time.perf_counter() - start, 2),
            }
        else:
            training = {"source": "none (does not learn)"}
        state = _checkpoint_bytes(model) if model.learns else None
        rows.append(RowSpec(name, "predictor", dict(options.get(name, {})), state, training))
    return rows


def _policy_row(name: str, config: AssistConfig, checkpoint, options: dict) -> RowSpec:
    """A policy's row: a trained agent's files travel as its checkpoint bytes."""
    if not needs_checkpoint(name):
        return RowSpec(name, "policy", dict(options), None, {"source": "none (a policy)"})
    from hoi_assist_env.envs.ppo_policy import agent_files

    policy = policy_class(name)(checkpoint, **options)
    policy.check_env_config(config.scenario, config.activity_set)
    training = {"source": f"checkpoint {checkpoint}", **policy.meta.get("training", {})}
    return RowSpec(name, "policy", dict(options), agent_files(checkpoint), training)


def _unpacked(files: dict[str, bytes], tmp: str) -> Path:
    for file, data in files.items():
        (Path(tmp) / file).write_bytes(data)
    return Path(tmp)


def policy_from_spec(spec: RowSpec):
    """The policy of a row (a predictor or a trained agent restored from its checkpoint bytes)."""
    if spec.kind == "policy":
        if spec.checkpoint is not None:
            with tempfile.TemporaryDirectory() as tmp:
                return policy_class(spec.name)(_unpacked(spec.checkpoint, tmp), **spec.config)
        return policy_class(spec.name)(**spec.config)
    model = make_predictor(row_predictor(spec.name), **spec.config)
    if spec.checkpoint is not None:
        with tempfile.TemporaryDirectory() as tmp:
            model.load(_unpacked(spec.checkpoint, tmp) / model.name)
    return PredictorPolicy(model)


def make_policy(
    name: str,
    checkpoint: str | Path | None = None,
    config: dict | None = None,
    env_config: AssistConfig | None = None,
    train_episodes_per_subject: int = 1,
    train_seed: int = 1000,
    progress: bool = True,
) -> tuple[object, dict]:
    """One policy by name (a predictor's or :data:`POLICIES`'), trained as :func:`prepare_rows`
    trains a row; returns it and how it was trained."""
    if not is_policy(name):
        predictor_class(row_predictor(name))  # unknown names list the available predictors
    spec = prepare_rows(
        [name],
        env_config or AssistConfig(),
        {name: checkpoint} if checkpoint is not None else None,
        {name: config} if config else None,
        train_episodes_per_subject,
        train_seed,
        progress,
    )[0]
    return policy_from_spec(spec), spec.training


def make_env(config: AssistConfig, policy, **kwargs) -> HOIAssistEnv:
    """The benchmark's env for ``config``: the observer render at reset only for a predictor
    that reads object appearance, the entities' crops only for one that reads them; ``info["truth"]`` (privileged) on, for the episode's label
    timeline and script in the scores and for the oracle row -- the other rows never read it;
    one decision per control step (:data:`~hoi_assist_env.envs.hoi_assist.CONTROL_DT_S`): the
    predictors read every frame, and a row's requests go out in the step it decides them."""
    predictor = getattr(policy, "predictor", None)
    fields = {k: getattr(config, k) for k in AssistConfig.__dataclass_fields__}
    kwargs.setdefault("object_appearance", bool(getattr(predictor, "uses_appearance", False)))
    kwargs.setdefault("visual_crops", bool(getattr(predictor, "uses_visual", False)))
    kwargs.setdefault("privileged_info", True)
    kwargs.setdefault("decision_interval_s", CONTROL_DT_S)
    return HOIAssistEnv(**fields, **kwargs)


def run_assist_episode(
    env: HOIAssistEnv,
    policy,
    seed: int,
    subject: int | None = None,
    on_step: Callable | None = None,
) -> dict:
    """One episode; returns its scores dict plus the label timeline and step timing.

    ``timeline``: per step the time (s), the true label, the predicted next label (-1: none) and
    the controller status.
    """
    options = {"subject": subject} if subject is not None else None
    obs, info = env.reset(seed=seed, options=options)
    if "truth" not in info:
        raise ValueError(
            "run_assist_episode scores the episode against its script (info['truth']): make the env with "
            "privileged_info=True (make_env does)"
        )
    policy.reset(info)
    timeline = {"time_s": [], "true": [], "predicted_next": [], "status": []}
    step_s = []
    if on_step is not None:
        on_step(env, obs, info, policy)
    while True:
        start = time.perf_counter()
        action = policy.act(obs, info)
        obs, _, terminated, truncated, info = env.step(action)
        step_s.append(time.perf_counter() - start)
        pred = policy.last_prediction
        timeline["time_s"].append(round(float(obs["time_s"][0]), 4))
        timeline["true"].append(int(info["truth"]["label"]))
        timeline["predicted_next"].append(-1 if pred is None else int(pred.next))
        timeline["status"].append(info["controller_status"])
        if on_step is not None:
            on_step(env, obs, info, policy)
        if terminated or truncated:
            break
    scores = dict(info["scores"])
    scores["script"] = [label_name(s) for s in info["truth"]["script"]]
    scores["away"] = info["truth"]["away"]
    scores["distractors"] = info["truth"]["distractors"]
    scores["steps"] = len(step_s)
    scores["wall_s"] = float(np.sum(step_s))
    return {"scores": scores, "timeline": timeline}
