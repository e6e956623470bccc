"""What a judge's outcome reason usually means, for people reading yields and doctor reports."""

from __future__ import annotations

_HINTS = (
    ("collision_at_pregrasp", "the pre-grasp already penetrates something: collision geometry in front of the pads or "
                              "fingertips, fingers opened too little, or the sampler places the hand too deep"),
    ("collision_at_shift", "the pose clears by less than the collision shift (2 mm): the pre-grasp grazes the "
                           "object, the table or a neighbour"),
    ("no_contact_after_close", "closing never touched the object or pushed it away: q_closed does not reach it, "
                               "contact candidates far from the finger surfaces, or one finger strikes first"),
    ("lost_contact_impulse", "the grip is too weak for the impulses: low friction, actuator force limits, "
                             "a light object that the 100 N pulse throws, or only one finger in contact"),
    ("lost_contact_lift", "the object slipped out while lifting: friction or squeeze force too low for its weight"),
    ("dropped", "contact kept but the object stayed on the table: it is pinned, or held only by a grazing contact"),
    ("sim_unstable", "the simulation diverged: very stiff or inverted inertias, overlapping geometry at the start"),
)


def reason_hint(reason: str) -> str:
    """The usual cause of an outcome reason (``collision_at_shift_+x``, ``lost_contact_lift_step_100``, ...)."""
    for prefix, text in _HINTS:
        if reason.startswith(prefix):
            return text
    return ""


def reason_family(reason: str) -> str:
    """A reason without its direction or step (``lost_contact_impulse_+x`` -> ``lost_contact_impulse``)."""
    for prefix, _ in _HINTS:
        if reason.startswith(prefix):
            return prefix
    return reason


def top_reasons(counts: dict[str, int], k: int = 3, *, families: bool = True, skip=("held", "collision_free")):
    """The ``k`` most frequent failure reasons as (reason, count), directions/steps merged if ``families``;
    refinements such as ``collision_at_pregrasp/table`` (a reason split by what was hit) are left out."""
    merged: dict[str, int] = {}
    for r, n in counts.items():
        if r in skip or "/" in r:
            continue
        key = reason_family(r) if families else r
        merged[key] = merged.get(key, 0) + int(n)
    return sorted(merged.items(), key=lambda kv: (-kv[1], kv[0]))[:k]
