"""A fold-by-fold benchmark's finished folds, kept on disk as they finish (``OUT/folds/``).

An interrupted ``benchmark prediction`` or ``benchmark anticipation`` keeps every fold it
finished; ``--resume`` runs only the others and gives the results an uninterrupted run gives
(each fold's predictor is made afresh and fitted from its own seed, so the folds are
independent). ``manifest.json`` says what was run; a resumed run must ask for the same.

Per fold (``test_subject`` s): ``fold_s.json`` (its scores, as in ``results.json``'s ``folds``)
and ``fold_s.npz`` (its episodes' runs: dataclass fields as arrays, ``<i>/<field>``), each
written whole (:func:`~hoi_assist_env.evaluation.files.write_atomic`), the ``.npz`` first.
"""

from __future__ import annotations

import dataclasses
import io
import json
from pathlib import Path
from typing import Any

import numpy as np

from hoi_assist_env.evaluation.files import write_atomic

FOLDS_DIR = "folds"
MANIFEST = "manifest.json"


def finished_folds(out: str | Path) -> list[int]:
    """The test subjects whose folds a run in ``out`` kept, in ascending order."""
    return sorted(int(p.stem.removeprefix("fold_")) for p in (Path(out) / FOLDS_DIR).glob("fold_*.json"))


class FoldStore:
    """``out/folds/`` for one run described by ``manifest`` (JSON-able: benchmark, predictor,
    options, dataset id, protocol, settings); ``run_type``: the dataclass of one episode's run."""

    def __init__(self, out: str | Path, manifest: dict, run_type: type) -> None:
        self.dir = Path(out) / FOLDS_DIR
        self.manifest = json.loads(json.dumps(manifest))  # as it reads back from disk
        self.run_type = run_type

    def check(self, resume: bool) -> None:
        """Refuse (``ValueError``) a resume with nothing to resume, or of a different run.
        Writes nothing."""
        if not resume:
            return
        path = self.dir / MANIFEST
        if not path.is_file():
            raise ValueError(
                f"{self.dir.parent} holds no interrupted run to resume (no {FOLDS_DIR}/{MANIFEST})"
            )
        try:
            saved = json.loads(path.read_text())
        except (OSError, json.JSONDecodeError) as err:
            raise ValueError(f"cannot read {path}: {err}") from None
        differ = sorted(k for k in {*saved, *self.manifest} if saved.get(k) != self.manifest.get(k))
        if differ:
            raise ValueError(
                f"--resume: {self.dir.parent} holds a different run ({', '.join(differ)} differ: "
                f"{', '.join(f'{k}={saved.get(k)!r}' for k in differ)}); "
                "run the same command, or choose another --out"
            )

    def begin(self, resume: bool) -> None:
        """Start keeping folds: a new run first removes the fold files an earlier run wrote here."""
        self.check(resume)
        self.dir.mkdir(parents=True, exist_ok=True)
        if not resume:
            for old in self.dir.glob("fold_*"):
                if old.suffix in (".json", ".npz"):
                    old.unlink()
        write_atomic(self.dir / MANIFEST, json.dumps(self.manifest, indent=1))

    def load(self, test_subject: Any) -> tuple[dict, list] | None:
        """The kept fold ``(scores, runs)`` of ``test_subject``, or None when it did not finish."""
        scores_path = self.dir / f"fold_{test_subject}.json"
        if not scores_path.is_file():
            return None
        scores = json.loads(scores_path.read_text())
        with np.load(self.dir / f"fold_{test_subject}.npz") as arrays:
            runs = []
            for i in range(scores.pop("_episodes")):
                values = {}
                for field in dataclasses.fields(self.run_type):
                    key = f"{i}/{field.name}"
                    if key in arrays:
                        value = arrays[key]
                        values[field.name] = value.item() if value.ndim == 0 else value
                runs.append(self.run_type(**values))
        return scores, runs

    def save(self, test_subject: Any, scores: dict, runs: list) -> None:
        """Keep a finished fold: its runs, then its scores (the scores mark it finished)."""
        arrays = {}
        for i, run in enumerate(runs):
            for field in dataclasses.fields(run):
                value = getattr(run, field.name)
                if value is not None:
                    arrays[f"{i}/{field.name}"] = np.asarray(value)
        buffer = io.BytesIO()
        np.savez(buffer, **arrays)
        write_atomic(self.dir / f"fold_{test_subject}.npz", buffer.getvalue())
        write_atomic(self.dir / f"fold_{test_subject}.json", json.dumps({**scores, "_episodes": len(runs)}))
