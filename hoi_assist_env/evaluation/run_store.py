"""A benchmark run's directory: its settings, its rows' checkpoints and one file per finished episode.

:class:`Task` is one row on one benchmark episode; :class:`RunStore` writes each finished
episode at once (atomically: a temporary file, then a rename), so an interrupted run keeps what it
finished and ``resume`` runs only the rest. :mod:`hoi_assist_env.evaluation.runner` runs the tasks.
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from hoi_assist_env.evaluation.assistance import RowSpec, episode_subject
from hoi_assist_env.evaluation.files import write_atomic

#: Manifest of a run directory (its settings), checked by ``resume``.
MANIFEST = "run.json"


@dataclass(frozen=True)
class Task:
    """One row on one episode: benchmark episode ``index`` (subject ``subject``, reset seed ``seed``)."""

    row: str
    index: int
    seed: int
    subject: int


def episode_tasks(rows: Sequence[str], episodes: int, seed: int) -> list[Task]:
    """Every row on every episode, episode by episode (a partial run holds paired episodes)."""
    return [Task(row, i, seed + i, episode_subject(i)) for i in range(episodes) for row in rows]


class RunStore:
    """A run's directory: ``run.json`` (settings), ``checkpoints/`` (fitted learners) and
    ``episodes/<row>/e<index>.json`` (scores) with ``.npz`` (timeline) per finished episode.

    Nothing a user saved is overwritten: a new run needs an empty or absent directory.
    """

    def __init__(self, out: str | Path) -> None:
        self.out = Path(out)

    # -- the manifest -----------------------------------------------------------------
    def create(self, manifest: dict) -> None:
        """Start a new run in ``out`` (absent or empty), or refuse naming the problem."""
        self.check_new()
        try:
            (self.out / "episodes").mkdir(parents=True, exist_ok=True)
            self._write(self.out / MANIFEST, json.dumps(manifest, indent=1).encode())
        except OSError as err:
            raise ValueError(f"cannot write into --out {self.out}: {err}") from None

    def check_new(self) -> None:
        """Refuse (``ValueError``) an ``out`` a new run cannot start in: a file, a directory
        holding anything (a run: resume it instead). Writes nothing."""
        if self.out.exists() and not self.out.is_dir():
            raise ValueError(f"--out {self.out} exists and is not a directory")
        if self.out.is_dir() and any(self.out.iterdir()):
            if (self.out / MANIFEST).is_file():
                raise ValueError(
                    f"{self.out} holds a benchmark run ({MANIFEST}): pass --resume to complete it, "
                    "or choose another --out"
                )
            raise ValueError(f"--out {self.out} is not empty; choose a new or empty directory")

    def update_manifest(self, manifest: dict) -> None:
        """Rewrite the settings of the run in ``out`` (rows added to it)."""
        self._write(self.out / MANIFEST, json.dumps(manifest, indent=1).encode())

    def manifest(self) -> dict:
        """The settings of the run in ``out`` (for ``resume``)."""
        path = self.out / MANIFEST
        if not path.is_file():
            raise ValueError(f"{self.out} holds no benchmark run to resume (no {MANIFEST})")
        try:
            return json.loads(path.read_text())
        except (OSError, json.JSONDecodeError) as err:
            raise ValueError(f"cannot read {path}: {err}") from None

    # -- checkpoints --------------------------------------------------------------------
    def save_rows(self, rows: Sequence[RowSpec]) -> None:
        """Keep each row (its options, training and checkpoint files) for ``resume``."""
        for row in rows:
            folder = self.out / "checkpoints" / row.name
            folder.mkdir(parents=True, exist_ok=True)
            for file, data in (row.checkpoint or {}).items():
                self._write(folder / file, data)
            meta = {"name": row.name, "kind": row.kind, "config": row.config, "training": row.training}
            self._write(folder / "row.json", json.dumps(meta, indent=1).encode())

    def load_rows(self, names: Sequence[str]) -> list[RowSpec]:
        """The rows :meth:`save_rows` kept."""
        rows = []
        for name in names:
            folder = self.out / "checkpoints" / name
            try:
                meta = json.loads((folder / "row.json").read_text())
            except (OSError, json.JSONDecodeError) as err:
                raise ValueError(f"cannot resume: row {name!r} was not saved in {folder} ({err})") from None
            files = {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.name != "row.json"}
            rows.append(RowSpec(meta["name"], meta["kind"], meta["config"], files or None, meta["training"]))
        return rows

    # -- episodes -----------------------------------------------------------------------
    def _path(self, task: Task, suffix: str) -> Path:
        return self.out / "episodes" / task.row / f"e{task.index:04d}{suffix}"

    def done(self, task: Task) -> bool:
        return self._path(task, ".json").is_file()

    def write_episode(self, task: Task, result: dict) -> None:
        """Write one finished episode: timeline first, then the scores (which mark it done)."""
        folder = self._path(task, "").parent
        folder.mkdir(parents=True, exist_ok=True)
        timeline = result["timeline"]
        codes = {s: i for i, s in enumerate(sorted(set(timeline["status"])))}
        arrays = {
            "time_s": np.asarray(timeline["time_s"], dtype=np.float32),
            "true": np.asarray(timeline["true"], dtype=np.int16),
            "predicted_next": np.asarray(timeline["predicted_next"], dtype=np.int16),
            "status": np.asarray([codes[s] for s in timeline["status"]], dtype=np.int8),
            "status_names": np.asarray(sorted(codes)),
        }
        tmp = self._path(task, ".tmp.npz")
        np.savez_compressed(tmp, **arrays)
        os.replace(tmp, self._path(task, ".npz"))
        record = {"task": asdict(task), "scores": result["scores"]}
        self._write(self._path(task, ".json"), json.dumps(record).encode())
        self._path(task, ".error.json").unlink(missing_ok=True)

    def write_error(self, task: Task, error: str) -> None:
        folder = self._path(task, "").parent
        folder.mkdir(parents=True, exist_ok=True)
        self._write(
            self._path(task, ".error.json"), json.dumps({"task": asdict(task), "error": error}).encode()
        )

    def episodes(self, rows: Sequence[str]) -> dict[str, dict[int, dict]]:
        """row -> episode index -> scores, of the finished episodes."""
        out: dict[str, dict[int, dict]] = {}
        for row in rows:
            out[row] = {}
            for path in sorted((self.out / "episodes" / row).glob("e*.json")):
                if path.name.endswith(".error.json"):
                    continue
                record = json.loads(path.read_text())
                out[row][int(record["task"]["index"])] = record["scores"]
        return out

    def errors(self) -> list[dict]:
        """The episodes that failed, with their row, seed and error."""
        return [json.loads(p.read_text()) for p in sorted((self.out / "episodes").glob("*/e*.error.json"))]

    @staticmethod
    def _write(path: Path, data: bytes) -> None:
        write_atomic(path, data)
