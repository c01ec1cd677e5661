"""The one table of actions, objects, labels and activities.

A *label* is an ``(action, object)`` tuple with a stable integer id: its index in :data:`LABELS`.
Ids are part of the on-disk dataset and checkpoint formats, so the table only ever grows at the
end; nothing is reordered or removed. ``object`` is ``None`` where no object is involved.

Pouring names its receiver in the action (``pour_into_mug``, ``pour_into_cup``,
``pour_into_tube``) and the poured container as the object, so ``(pour_into_cup, bottle)`` and
``(pour_into_tube, bottle)`` stay two labels while every label keeps one object to fetch.

Sources: the first paper's atomic actions (pick up mug, drink, pick up phone, talk on phone,
pick up biscuit, eat, pick up can, pour can -> mug, and the "having a meal" chain), the second
paper's single-person (SPHOI) actions (approach, retreat, lift, place, pour bottle -> cup and
-> tube, check tube) and working activity (work on laptop, solve on notebook), plus ``wait``
(the human waits for an object out of reach) and ``idle`` (a pause between activities).
"""

from __future__ import annotations

from dataclasses import dataclass

#: Objects a label can name; the same names as the world's object bodies.
OBJECTS: tuple[str, ...] = (
    "mug",
    "can",
    "biscuit_box",
    "phone",
    "bottle",
    "cup",
    "test_tube",
    "laptop",
    "notebook",
)

ACTIONS: tuple[str, ...] = (
    "idle",
    "wait",
    "pick_up",
    "drink",
    "talk",
    "eat",
    "pour_into_mug",
    "approach",
    "lift",
    "pour_into_cup",
    "pour_into_tube",
    "check",
    "place",
    "retreat",
    "work",
    "solve",
)

#: Vocabulary objects the robot can bring within reach, in vocabulary order: the row order of
#: every per-object forecast (``Prediction.need_probs``). The test tube is brought in its rack;
#: the phone stays in its stand (not fetchable); the laptop (1.4 kg) and the notebook (flat,
#: 148 mm wide) cannot be grasped. Tested against the world's object catalogue.
FETCHABLE_OBJECTS: tuple[str, ...] = ("mug", "can", "biscuit_box", "bottle", "cup", "test_tube")

Label = tuple[str, "str | None"]

#: Every label, in id order (append only).
LABELS: tuple[tuple[str, str | None], ...] = (
    ("idle", None),
    # first paper: daily activities
    ("pick_up", "mug"),
    ("drink", "mug"),
    ("pick_up", "phone"),
    ("talk", "phone"),
    ("pick_up", "biscuit_box"),
    ("eat", "biscuit_box"),
    ("pick_up", "can"),
    ("drink", "can"),
    ("pour_into_mug", "can"),
    # second paper: working with tubes (SPHOI) and working activity
    ("approach", "bottle"),
    ("lift", "bottle"),
    ("pour_into_cup", "bottle"),
    ("pour_into_tube", "bottle"),
    ("place", "bottle"),
    ("retreat", "bottle"),
    ("approach", "test_tube"),
    ("lift", "test_tube"),
    ("check", "test_tube"),
    ("place", "test_tube"),
    ("retreat", "test_tube"),
    ("work", "laptop"),
    ("solve", "notebook"),
    # waiting for an object that is out of reach
    ("wait", "mug"),
    ("wait", "can"),
    ("wait", "biscuit_box"),
    ("wait", "phone"),
    ("wait", "bottle"),
    ("wait", "cup"),
    ("wait", "test_tube"),
)

_LABEL_IDS: dict[tuple[str, str | None], int] = {label: i for i, label in enumerate(LABELS)}

#: Label id used for frames that carry no label (dropped before scoring).
IGNORE = -1


def label_id(action: str, obj: str | None) -> int:
    """Stable integer id of ``(action, obj)``; unknown tuples list the valid ones."""
    try:
        return _LABEL_IDS[(action, obj)]
    except KeyError:
        raise KeyError(f"unknown label ({action!r}, {obj!r}); valid labels: {list(LABELS)}") from None


def label_of(index: int) -> tuple[str, str | None]:
    """The ``(action, object)`` tuple with id ``index``."""
    if not 0 <= int(index) < len(LABELS):
        raise KeyError(f"label id {index} out of range 0..{len(LABELS) - 1}")
    return LABELS[int(index)]


def label_name(index: int) -> str:
    """Human-readable name: ``"drink mug"``, ``"idle"``."""
    action, obj = label_of(index)
    return action if obj is None else f"{action} {obj}"


def wait_label(obj: str) -> int:
    """Id of ``(wait, obj)``: the human waits for ``obj`` to come within reach."""
    return label_id("wait", obj)


#: The receiver a pouring action needs within reach.
POUR_RECEIVERS: dict[str, str] = {
    "pour_into_mug": "mug",
    "pour_into_cup": "cup",
    "pour_into_tube": "test_tube",
}


def required_in_reach(label: int) -> tuple[str, ...]:
    """Objects that segment ``label`` needs within reach before it can start.

    Picking up, approaching, working on the laptop and solving on the notebook need their own
    object; pouring needs its receiver (the poured container is already in hand). The one
    owner of this rule: the human driver waits on it, the scenario, the referee and the need
    forecasts read it.
    """
    action, obj = label_of(label)
    if action in ("pick_up", "approach", "work", "solve"):
        return (obj,)
    if action in POUR_RECEIVERS:
        return (POUR_RECEIVERS[action],)
    return ()


@dataclass(frozen=True)
class Activity:
    """A named chain of segments (for documentation, grammars and reporting).

    Attributes:
        name: identifier, e.g. ``"having_meal"``.
        labels: the label ids of its segments, in order.
        source: which paper's dataset it mirrors.
    """

    name: str
    labels: tuple[int, ...]
    source: str


def _chain(*pairs: tuple[str, str | None]) -> tuple[int, ...]:
    return tuple(label_id(a, o) for a, o in pairs)


#: The activities of both papers.
ACTIVITIES: dict[str, Activity] = {
    a.name: a
    for a in (
        Activity("drinking_mug", _chain(("pick_up", "mug"), ("drink", "mug")), "paper 1"),
        Activity("talking_on_phone", _chain(("pick_up", "phone"), ("talk", "phone")), "paper 1"),
        Activity("eating", _chain(("pick_up", "biscuit_box"), ("eat", "biscuit_box")), "paper 1"),
        Activity("drinking_can", _chain(("pick_up", "can"), ("drink", "can")), "paper 1"),
        Activity("pouring", _chain(("pick_up", "can"), ("pour_into_mug", "can")), "paper 1"),
        Activity(
            "having_meal",
            _chain(("pick_up", "can"), ("pour_into_mug", "can"), ("pick_up", "mug"), ("drink", "mug")),
            "paper 1",
        ),
        Activity(
            "pouring_into_cup",
            _chain(
                ("approach", "bottle"),
                ("lift", "bottle"),
                ("pour_into_cup", "bottle"),
                ("place", "bottle"),
                ("retreat", "bottle"),
            ),
            "paper 2 (SPHOI)",
        ),
        Activity(
            "pouring_into_tube",
            _chain(
                ("approach", "bottle"),
                ("lift", "bottle"),
                ("pour_into_tube", "bottle"),
                ("place", "bottle"),
                ("retreat", "bottle"),
            ),
            "paper 2 (SPHOI)",
        ),
        Activity(
            "checking_tube",
            _chain(
                ("approach", "test_tube"),
                ("lift", "test_tube"),
                ("check", "test_tube"),
                ("place", "test_tube"),
                ("retreat", "test_tube"),
            ),
            "paper 2 (SPHOI)",
        ),
        Activity("working", _chain(("work", "laptop"), ("solve", "notebook")), "paper 2 (SPHOI, MPHOI)"),
    )
}
