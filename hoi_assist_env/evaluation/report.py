"""The results page, generated from benchmark results (``hoi-assist benchmark report``).

:func:`report` turns results directories (each holding a ``results.json`` of ``benchmark
assist``, ``anticipation``, ``prediction`` or ``fetch``) into one Markdown page: a section per
closed-loop run, one table per dataset for the offline benchmarks, and the fetch benchmark's
summary, each stamped with the package version, dataset, seeds, machine and date its
``results.json`` records. The page depends on nothing but those files, so rerunning the command
on the stored results reproduces it byte for byte. :func:`headline` is the first closed-loop
table, which the README carries between :data:`HEADLINE_BEGIN` and :data:`HEADLINE_END`.
"""

from __future__ import annotations

import json
from pathlib import Path

from hoi_assist_env.evaluation.anticipation import HEADLINE_HORIZON_S, rank_agreement, recorded_scenario
from hoi_assist_env.evaluation.assist_results import FORMAT_VERSION, markdown_table, paired_cell, table_note
from hoi_assist_env.evaluation.prediction import (
    MARKDOWN_HEADER,
    anticipation_table,
    markdown_row,
    per_label_table,
)
from hoi_assist_env.evaluation.provenance import result_name
from hoi_assist_env.metrics.assistance import paired_difference

#: The README's headline table lies between these lines (kept; everything between is replaced).
HEADLINE_BEGIN = "<!-- headline results: written by `hoi-assist benchmark report --readme`, do not edit -->"
HEADLINE_END = "<!-- end of headline results -->"
BENCHMARKS = ("assist", "anticipation", "prediction", "fetch", "speed")


def load_results(directories: list[str | Path]) -> list[tuple[str, dict]]:
    """(directory as given, its ``results.json``) per directory, or a clear error."""
    out = []
    for d in directories:
        path = Path(d) / "results.json"
        if not path.is_file():
            raise FileNotFoundError(
                f"{d} has no results.json (run a `hoi-assist benchmark` command into it first)"
            )
        results = json.loads(path.read_text())
        benchmark = results.get("benchmark", "prediction")
        if benchmark not in BENCHMARKS:
            raise ValueError(f"{path}: unknown benchmark {benchmark!r}; this page knows {list(BENCHMARKS)}")
        if benchmark == "assist" and results.get("format_version") != FORMAT_VERSION:
            raise ValueError(
                f"{path}: an assistance results.json of format {results.get('format_version', 1)}; this "
                f"version reads format {FORMAT_VERSION}: rerun `hoi-assist benchmark assist`"
            )
        out.append((str(d), results))
    return out


def stamp(results: dict, where: str) -> str:
    """One line naming what produced ``results``: directory, package, dataset, seeds, machine, date."""
    dataset = results.get("dataset") or {}
    parts = [f"`{where}`", f"package {results.get('package_version', 'not recorded')}"]
    if results.get("mujoco_version"):
        parts.append(f"MuJoCo {results['mujoco_version']}")
    if dataset:
        parts.append(
            f"dataset {dataset.get('id')} (seed {dataset.get('seed')}, {dataset.get('episodes')} episodes)"
        )
    if "seed" in results:
        count = results.get("episodes", results.get("trials"))
        parts.append(
            f"seeds {results['seed']}..{results['seed'] + count - 1}" if count else f"seed {results['seed']}"
        )
    parts.append(_where_and_when(results))
    return "Source: " + ", ".join(parts) + "."


def _where_and_when(results: dict) -> str:
    """The machine and date ``results`` was measured on; for a run completed or extended by
    ``--resume``, those of every invocation as far as they were recorded."""
    machine = results.get("machine", "not recorded")
    earlier = (results.get("timing") or {}).get("earlier") or []
    if not earlier:
        return f"machine {machine}, measured {results.get('measured_utc', 'on a date not recorded')}"
    n = len(earlier) + 1
    if not all("measured_utc" in e for e in earlier):
        return (
            f"machine {machine}, measured {results.get('measured_utc')} "
            f"(the last of {n} invocations; the earlier ones' machines and dates were not recorded)"
        )
    dates = sorted({e["measured_utc"] for e in earlier} | {results["measured_utc"]})
    machines = list(dict.fromkeys([*(e["machine"] for e in earlier), results["machine"]]))
    when = dates[0] if len(dates) == 1 else f"{dates[0]} to {dates[-1]}"
    return f"machine {'; '.join(machines)}, measured {when} in {n} invocations"


FETCH_HEADER = (
    "| trials | seeds | perception | success | median time per fetch (s) | robot-human contacts (peak N) |\n"
    "|---|---|---|---|---|---|"
)


def _fetch_row(results: dict) -> str:
    t = results["time_per_fetch_s"]
    median = "-" if t["median"] is None else f"{t['median']:.1f}"
    first, count = results["seed"], results["trials"]
    return (
        f"| {count} | {first}..{first + count - 1} | {results['perception']} | "
        f"{100 * results['success_rate']:.0f}% | {median} "
        f"| {results['human_contacts']} ({results['human_contact_peak_n']:.0f}) |"
    )


SPEED_NOTE = (
    "Printed by the scripts in `benchmarks/` (each row names its command; `--out DIR` keeps the "
    "figures for this page), never asserted: machines differ by 3x per core and a shared machine's "
    "load moves wall-clock figures, so compare ratios measured in the same run (env step time over "
    "`mj_step`'s, vectorised over looped) rather than absolute rates across rows."
)


def speed_table(results: list[dict]) -> str:
    """One row per figure of the speed ``results``, in the order their scripts printed them; each
    script's command on its first row."""
    rows = [
        f"| {name} | {value} | {'`' + r['command'] + '`' if i == 0 else 'same'} |"
        for r in results
        for i, (name, value) in enumerate(r["figures"])
    ]
    return "| figure | value | command |\n|---|---|---|\n" + "\n".join(rows)


def _by_dataset(runs: list[tuple[str, dict]]) -> dict[str, list[tuple[str, dict]]]:
    groups: dict[str, list[tuple[str, dict]]] = {}
    for where, results in runs:
        groups.setdefault(results["dataset"]["id"], []).append((where, results))
    return groups


def _dataset_name(results: dict) -> str:
    d = results["dataset"]
    return (
        f"dataset {d['id']} ({recorded_scenario(d)}, {d.get('activity_set')}, {d.get('episodes')} episodes)"
    )


def _ranks(values: list[float], descending: bool) -> list[int]:
    """1-based rank of each value (1: the largest when ``descending``; ties share the best rank)."""
    return [1 + sum((w > v) if descending else (w < v) for w in values) for v in values]


def _paired_wait(assist: dict, a: str, b: str) -> dict:
    """Paired difference of the human wait of rows ``a`` minus ``b`` over the episodes (reset
    seeds) both finished, in episode order, as the closed-loop table pairs its rows."""
    other = {e["seed"]: e["human_wait_s"] for e in assist["rows"][b]["per_episode"]}
    pairs = [
        (e["human_wait_s"], other[e["seed"]]) for e in assist["rows"][a]["per_episode"] if e["seed"] in other
    ]
    return paired_difference([x for x, _ in pairs], [y for _, y in pairs])


def separated_pairs(
    names: list[str], ap: list[float], assist: dict
) -> tuple[list[tuple[str, str, bool]], int]:
    """The pairs of ``names`` whose closed-loop waits the paired interval separates, each as
    (shorter wait, longer wait, whether the offline AP orders them the same way), and how many do."""
    separated = []
    for i in range(len(names)):
        for j in range(i + 1, len(names)):
            p = _paired_wait(assist, names[i], names[j])
            if p["separates"]:
                first, second = (i, j) if p["mean"] < 0 else (j, i)
                separated.append((names[first], names[second], bool(ap[first] > ap[second])))
    return separated, sum(ok for _, _, ok in separated)


def agreement_section(group: list[dict], assist: dict, where: str) -> str | None:
    """Offline against closed loop: the predictors of ``group`` (one anticipation dataset) that the
    closed-loop run ``assist`` (from ``where``) also ran, ranked by need AP at the headline horizon
    and by mean human wait, with Spearman's correlation, and per predictor the paired difference of
    its wait against the next one in the closed loop's order (whether the closed loop separates
    them at all); None when fewer than two are shared or the dataset was recorded in another
    scenario or activity set."""
    agreement = rank_agreement(group, assist)
    if agreement is None:
        return None
    names, ap, wait = agreement["predictors"], agreement["ap"], agreement["wait_s"]
    ap_rank, wait_rank = _ranks(ap, descending=True), _ranks(wait, descending=False)
    by_wait = sorted(range(len(names)), key=lambda i: wait[i])
    against_next = {names[i]: "-" for i in by_wait}
    for i, j in zip(by_wait, by_wait[1:]):
        against_next[names[i]] = f"{paired_cell(_paired_wait(assist, names[i], names[j]))} ({names[j]})"
    rows = "\n".join(
        f"| {names[i]} | {ap[i]:.2f} | {ap_rank[i]} | {wait[i]:.1f} | {wait_rank[i]} | {against_next[names[i]]} |"
        for i in sorted(range(len(names)), key=lambda i: -ap[i])
    )
    separated, agreeing = separated_pairs(names, ap, assist)
    verdict = ", ".join(
        f"{a} before {b}" + ("" if ok else " (offline: the other way)") for a, b, ok in separated
    )
    return (
        f"Offline against the closed loop (`{where}`): Spearman's rank correlation "
        f"**{agreement['spearman']:+.2f}** between need AP at {HEADLINE_HORIZON_S:g} s and minus the mean "
        f"human wait, over the {len(names)} predictors both ran (+1: the offline benchmark ranks them as "
        "the closed loop does). The last column is the paired difference of the wait against the next "
        "predictor in the closed loop's order (95% paired bootstrap interval, bold where it excludes 0): "
        "where it includes 0 the closed loop does not order the two. Of the "
        f"{len(names) * (len(names) - 1) // 2} pairs, the closed loop separates {len(separated)} "
        f"(paired interval excluding 0) and the offline AP orders {agreeing} of them the same way"
        + (f": {verdict}." if separated else ".")
        + "\n\n"
        f"| predictor | need AP at {HEADLINE_HORIZON_S:g} s | rank | human wait (s) | rank "
        "| closed loop: wait vs the next (s) |\n"
        "|---|---|---|---|---|---|\n" + rows
    )


def _prediction_section(group: list[tuple[str, dict]]) -> list[str]:
    """The parts of one dataset's next-segment prediction section: the table (privileged rows
    first, then by predictor, online before offline, by options), the per-label table, stamps."""
    rows = sorted(
        (r for _, r in group),
        key=lambda r: (
            not r.get("privileged"),
            r["predictor"],
            r.get("evaluation") == "offline",
            result_name(r),
        ),
    )
    return [
        f"## Next-segment prediction: {_dataset_name(group[0][1])}",
        MARKDOWN_HEADER + "\n" + "\n".join(markdown_row(r) for r in rows),
        "Per label, frame-wise F1 of the label recognised now / of the label predicted 500 ms "
        "ahead against the true label 15 frames later (the first paper's protocol):\n\n"
        + per_label_table(rows),
        *(stamp(r, w) for w, r in group),
    ]


def _speed_section(speed: list[tuple[str, dict]]) -> list[str]:
    """The parts of the speed section: the note, one table of every figure, each script's extra
    tables, the stamps."""
    tables = [
        f"{name} (`{r['command']}`):\n\n{table}"
        for _, r in speed
        for name, table in r.get("tables", {}).items()
    ]
    return [
        "## Speed and resources",
        SPEED_NOTE,
        speed_table([r for _, r in speed]),
        *tables,
        *(stamp(r, w) for w, r in speed),
    ]


def report(directories: list[str | Path], command: str) -> str:
    """The results page (Markdown) for ``directories``; ``command`` is printed as its source."""
    runs = load_results(directories)
    parts = [
        "# Results",
        f"Generated by `{command}` from the `results.json` files named under each table; not edited "
        "by hand. Rerunning the command on the same files writes this page byte for byte.",
    ]
    for where, results in runs:
        if results.get("benchmark") == "assist":
            env = results["env"]
            parts.append(f"## Closed loop: {results['env_id']}, `{env['activity_set']}`")
            parts.append(markdown_table(results) + "\n\n" + table_note(results))
            parts.append(stamp(results, where))
    offline = [r for r in runs if r[1].get("benchmark") == "anticipation"]
    for group in _by_dataset(offline).values():
        parts.append(f"## Need forecasts offline: {_dataset_name(group[0][1])}")
        parts.append(anticipation_table([r for _, r in group], None))
        parts.extend(stamp(r, w) for w, r in group)
        for where, results in runs:
            if results.get("benchmark") == "assist":
                section = agreement_section([r for _, r in group], results, where)
                if section is not None:
                    parts.append(section)
    prediction = [r for r in runs if r[1].get("benchmark", "prediction") == "prediction"]
    for group in _by_dataset(prediction).values():
        parts.extend(_prediction_section(group))
    fetch = [(w, r) for w, r in runs if r.get("benchmark") == "fetch"]
    if fetch:
        parts.append("## Fetch benchmark")
        parts.append(FETCH_HEADER + "\n" + "\n".join(_fetch_row(r) for _, r in fetch))
        parts.extend(stamp(r, w) for w, r in fetch)
    speed = [(w, r) for w, r in runs if r.get("benchmark") == "speed"]
    if speed:
        parts.extend(_speed_section(speed))
    if len(parts) == 2:
        raise ValueError("none of the directories holds results this page shows")
    return "\n\n".join(parts) + "\n"


def headline(directories: list[str | Path]) -> str:
    """The first closed-loop table of ``directories`` with its note and source, for the README."""
    for where, results in load_results(directories):
        if results.get("benchmark") == "assist":
            return markdown_table(results) + "\n\n" + table_note(results) + "\n\n" + stamp(results, where)
    raise ValueError(
        "--readme needs a closed-loop (benchmark assist) results directory among the directories"
    )


def replace_headline(readme: str, table: str) -> str:
    """``readme`` with the text between :data:`HEADLINE_BEGIN` and :data:`HEADLINE_END` replaced."""
    if readme.count(HEADLINE_BEGIN) != 1 or readme.count(HEADLINE_END) != 1:
        raise ValueError(f"the README must hold the lines {HEADLINE_BEGIN!r} and {HEADLINE_END!r} once each")
    head, rest = readme.split(HEADLINE_BEGIN)
    _, tail = rest.split(HEADLINE_END)
    return head + HEADLINE_BEGIN + "\n" + table + "\n" + HEADLINE_END + tail
