"""The figures a speed script prints, kept for ``--out DIR``.

Every script prints its figures as ``name: value`` lines through :class:`SpeedRecord`; with
``--out DIR`` it also writes ``DIR/results.json`` (benchmark ``"speed"``: the command that
produced it, the figures in the order printed, extra tables, and the package, MuJoCo version,
machine and date), from which ``hoi-assist benchmark report`` writes the Results page's speed
section. Nothing is asserted: speeds depend on the machine and its load.
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

from _machine import machine_description

from hoi_assist_env.evaluation.files import write_atomic
from hoi_assist_env.evaluation.provenance import provenance


def command_line(argv: list[str]) -> str:
    """``python benchmarks/SCRIPT ARGS`` for ``argv`` (``sys.argv``), ``--out DIR`` left out."""
    args, skip = [], False
    for a in argv[1:]:
        if skip:
            skip = False
        elif a == "--out":
            skip = True
        elif not a.startswith("--out="):
            args.append(a)
    return " ".join(["python", f"benchmarks/{Path(argv[0]).name}", *args])


class SpeedRecord:
    """Prints figures and keeps them, in order, for :meth:`write`.

    ``figure(name, value)`` prints ``name: value``; ``table(name, markdown)`` prints and keeps a
    Markdown table (e.g. segment statistics); ``note(text)`` prints without keeping.
    """

    def __init__(self) -> None:
        self.command = command_line(sys.argv)
        self.figures: list[list[str]] = []
        self.tables: dict[str, str] = {}
        print(f"machine: {machine_description()}")
        load = ", ".join(f"{v:.2f}" for v in os.getloadavg())
        self.figure("load average at the start (1, 5, 15 min; the machine's cores are shared)", load)

    def figure(self, name: str, value: str) -> None:
        print(f"{name}: {value}")
        self.figures.append([name, value])

    def table(self, name: str, markdown: str) -> None:
        print(f"{name}:\n{markdown}")
        self.tables[name] = markdown

    @staticmethod
    def note(text: str) -> None:
        print(text)

    def write(self, out: str | Path | None) -> Path | None:
        """``out/results.json`` (None: nothing written); returns its path."""
        if out is None:
            return None
        path = Path(out) / "results.json"
        path.parent.mkdir(parents=True, exist_ok=True)
        results = {
            "benchmark": "speed",
            "command": self.command,
            "figures": self.figures,
            "tables": self.tables,
            **provenance(),
        }
        write_atomic(path, json.dumps(results, indent=1))
        print(f"wrote {path}")
        return path


def add_out_argument(parser) -> None:
    """The ``--out DIR`` option every speed script takes."""
    parser.add_argument(
        "--out", help="also write the figures to DIR/results.json (for `hoi-assist benchmark report`)"
    )
