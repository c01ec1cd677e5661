"""The assistance benchmark's results: per-row summaries, paired differences, tables, figures.

``results.json`` (format 2) holds the run's settings, per row (``rows``) its summary
(:func:`~hoi_assist_env.metrics.assistance.summarise_assistance`: the mean human wait with its
95% bootstrap interval, wrong fetches, fetch success, ...), per-subject summaries and every
episode's scores, and ``paired``: for every row, the paired difference of the human wait against
each baseline (``reactive``, ``fetch_all``, ``prior``) and against the privileged ``oracle`` when
it ran -- the mean over the episodes both ran of ``wait_row - wait_other`` with its 95% paired
bootstrap interval (10,000 resamples, seeded; ``design/metrics.md``). Negative: the row waits less.
"""

from __future__ import annotations

import json
from pathlib import Path

from hoi_assist_env.evaluation.assistance import BASELINES
from hoi_assist_env.evaluation.files import write_atomic
from hoi_assist_env.evaluation.provenance import provenance
from hoi_assist_env.metrics.assistance import paired_difference, summarise_assistance, summarise_by_subject

FORMAT_VERSION = 2
#: The figure rows are paired on.
PAIRED_METRIC = "human_wait_s"
#: Rows that see nothing (marked "blind" in tables) and those that read the truth ("privileged").
BLIND = ("fetch_all", "prior")
PRIVILEGED = ("oracle",)
#: The rows every row is paired against, in table order (those that ran).
PAIRED_AGAINST = (*BASELINES, *PRIVILEGED)


def summarise_run(
    manifest: dict, specs: dict[str, dict], episodes: dict[str, dict[int, dict]], errors: list[dict]
) -> dict:
    """``results.json`` of a run: ``specs`` is row -> its ``kind``, ``config`` and ``training``;
    ``episodes`` is row -> episode index -> scores."""
    rows_meta = specs
    rows = {}
    for name in manifest["row_names"]:
        done = episodes.get(name, {})
        per_episode = [done[i] for i in sorted(done)]
        meta = rows_meta[name]
        rows[name] = {
            "kind": meta["kind"],
            "privileged": name in PRIVILEGED,
            "blind": name in BLIND,
            "config": meta["config"],
            "training": meta["training"],
            "episodes": len(per_episode),
            "summary": summarise_assistance(per_episode) if per_episode else None,
            "per_subject": summarise_by_subject(per_episode) if per_episode else {},
            "per_episode": per_episode,
        }
    paired = {}
    for name in manifest["row_names"]:
        paired[name] = {}
        for base in PAIRED_AGAINST:
            if base == name or base not in episodes:
                continue
            common = sorted(set(episodes.get(name, {})) & set(episodes[base]))
            paired[name][base] = paired_difference(
                [episodes[name][i][PAIRED_METRIC] for i in common],
                [episodes[base][i][PAIRED_METRIC] for i in common],
            )
    expected = manifest["episodes"] * len(manifest["row_names"])
    finished = sum(len(v) for v in episodes.values())
    return {
        "benchmark": "assist",
        "format_version": FORMAT_VERSION,
        "env_id": f"hoi_assist_env/HOIAssist-{manifest['env']['scenario']}",
        "episodes": manifest["episodes"],
        "seed": manifest["seed"],
        "env": manifest["env"],
        "row_names": manifest["row_names"],
        "rows": rows,
        "paired_metric": PAIRED_METRIC,
        "paired": paired,
        "complete": finished == expected and not errors,
        "errors": errors,
        **provenance(),
    }


def _interval(s: dict | None, digits: int = 1) -> str:
    if not s or not s.get("n"):
        return "-"
    lo, hi = s["ci95"]
    return f"{s['mean']:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"


def paired_cell(p: dict | None) -> str:
    """A paired difference (:func:`~hoi_assist_env.metrics.assistance.paired_difference`) as a
    table cell, ``+12.1 [-1.5, +32.3]``, bold where its interval excludes 0; ``-`` when empty."""
    if not p or not p.get("n"):
        return "-"
    lo, hi = p["ci95"]
    cell = f"{p['mean']:+.1f} [{lo:+.1f}, {hi:+.1f}]"
    return f"**{cell}**" if p["separates"] else cell


def row_label(name: str) -> str:
    """The row's name as tables print it: privileged and blind rows marked."""
    return name + (" (privileged)" if name in PRIVILEGED else " (blind)" if name in BLIND else "")


def compared_rows(results: dict) -> list[str]:
    """The rows of :data:`PAIRED_AGAINST` this run's table has a column for: the baselines always,
    the oracle when some row is paired against it."""
    paired = results["paired"].values()
    return [b for b in PAIRED_AGAINST if b in BASELINES or any(b in p for p in paired)]


def table_header(compared: list[str]) -> str:
    """The results table's header for the paired columns ``compared``."""
    cells = ["policy", "human wait (s)", *(f"vs {b}" for b in compared), "wrong fetches / episode"]
    cells += [
        "fetch success",
        "time per fetch (s)",
        "delivery margin (s)",
        "robot-human contacts",
        "episodes",
    ]
    return "| " + " | ".join(cells) + " |\n" + "|---" * len(cells) + "|"


def markdown_table(results: dict) -> str:
    """The results table: one line per row, paired differences in bold where they separate."""
    compared = compared_rows(results)
    lines = [table_header(compared)]
    for name in results["row_names"]:
        row = results["rows"][name]
        s = row["summary"]
        paired = results["paired"].get(name, {})
        if s is None:
            lines.append(f"| {row_label(name)} |" + " - |" * (len(compared) + 6) + " 0 |")
            continue
        rate = s["fetch_success_rate"]
        success = "-" if rate is None or rate != rate else f"{100 * rate:.0f}%"
        cells = [
            row_label(name),
            _interval(s["human_wait_s"]),
            *(paired_cell(paired.get(b)) if b != name else "(baseline)" for b in compared),
            _interval(s["wrong_fetches"]["per_episode"], 2),
            success,
            _interval(s["time_per_fetch_s"]),
            _interval(s["delivery_margin_s"]),
            str(s["human_contacts"]),
            str(s["episodes"]),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def table_note(results: dict) -> str:
    """One paragraph naming what the table's figures are (and what is missing)."""
    env = results["env"]
    note = (
        f"*{results['env_id']} ({env['activity_set']}), {results['episodes']} paired episodes "
        f"(subjects 1-6 in turn, reset seeds {results['seed']}..{results['seed'] + results['episodes'] - 1}), "
        f"{env['perception']} perception, {env['noise']} noise, {env['max_episode_seconds']:g} s limit. "
        "Mean human wait per episode with its 95% bootstrap interval; 'vs X': mean paired difference "
        "of the wait against row X with its 95% paired bootstrap interval (10,000 resamples), bold "
        "where it excludes 0 (negative: waits less).*"
    )
    if not results["complete"]:
        note += f" **Incomplete run: {len(results['errors'])} episode(s) failed (see `errors`).**"
    return note


def write_results(results: dict, out: str | Path, figures: bool = True) -> Path:
    """Write ``results.json``, ``results.md`` and (``figures``) the PNG figures into ``out``."""
    out = Path(out)
    write_atomic(out / "results.json", json.dumps(results, indent=1))
    write_atomic(out / "results.md", markdown_table(results) + "\n\n" + table_note(results) + "\n")
    if figures:
        from hoi_assist_env.viz.figures import assistance_figures

        assistance_figures(results, out)
    return out


def format_errors(errors: list[dict]) -> list[str]:
    """One line per failed episode: row, episode, subject, seed and error."""
    return [
        f"episode {e['task']['index']} (subject {e['task']['subject']}, seed {e['task']['seed']}) "
        f"of {e['task']['row']}: {e['error']}"
        for e in errors
    ]
