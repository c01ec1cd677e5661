"""Per-episode figures behind a closed-loop table, read from its ``results.json`` alone.

``hoi-assist benchmark compare RUN --details`` prints them under the table: for every row, the
deliveries made before the need (the delivery margin > 0) of those that met a need, the failed
fetches by cause, the episodes that ran to the time limit with the human waiting (their indices,
0-based: reset seed = run seed + index) and the robot-human contacts with their episodes; for
every pair of rows the table compares (``vs X`` columns), in how many episodes the row waited
less and longer than X (a difference beyond :data:`TIE_S` either way).
"""

from __future__ import annotations

import numpy as np

from hoi_assist_env.evaluation.assist_results import compared_rows, row_label

#: Waits closer than this (s) count as the same in the less / longer counts.
TIE_S = 0.5


def row_details(row: dict) -> dict:
    """The figures of one row's ``per_episode`` list (see the module docstring)."""
    episodes = row["per_episode"]
    margins = np.concatenate(
        [np.asarray(e["delivery_margins_s"], dtype=float) for e in episodes] + [np.zeros(0)]
    )
    causes: dict[str, int] = {}
    for e in episodes:
        for cause, count in e["failure_causes"].items():
            causes[cause] = causes.get(cause, 0) + int(count)
    return {
        "deliveries_before_need": int(np.count_nonzero(margins > 0)),
        "deliveries_meeting_a_need": len(margins),
        "failed_fetches": int(sum(e["failed_fetches"] for e in episodes)),
        "failure_causes": dict(sorted(causes.items(), key=lambda item: (-item[1], item[0]))),
        "at_time_limit": [i for i, e in enumerate(episodes) if e["truncated"] and e["human_wait_s"] > 0],
        "contact_episodes": [i for i, e in enumerate(episodes) if e["human_contacts"]],
        "contacts": int(sum(e["human_contacts"] for e in episodes)),
    }


def episode_wins(results: dict, row: str, other: str) -> tuple[int, int]:
    """(episodes where ``row`` waited less than ``other``, episodes where it waited longer)."""
    mine = np.array([e["human_wait_s"] for e in results["rows"][row]["per_episode"]])
    theirs = np.array([e["human_wait_s"] for e in results["rows"][other]["per_episode"]])
    difference = mine - theirs
    return int(np.count_nonzero(difference < -TIE_S)), int(np.count_nonzero(difference > TIE_S))


def details_text(results: dict) -> str:
    """The Markdown list ``compare --details`` prints for one closed-loop run."""
    lines = []
    against = compared_rows(results)
    for name, row in results["rows"].items():
        d = row_details(row)
        causes = ", ".join(f"{k} {v}" for k, v in d["failure_causes"].items()) or "none"
        pairs = "; ".join(
            "vs {}: less in {}, longer in {}".format(other, *episode_wins(results, name, other))
            for other in against
            if other != name and other in results["rows"]
        )
        lines.append(
            f"- {row_label(name)}: {d['deliveries_before_need']} of {d['deliveries_meeting_a_need']} "
            f"deliveries before the need; {d['failed_fetches']} failed fetches ({causes}); at the time "
            f"limit: {len(d['at_time_limit'])} {d['at_time_limit']}; robot-human contacts {d['contacts']} "
            f"(episodes {d['contact_episodes']}); {pairs}"
        )
    return "\n".join(lines)
