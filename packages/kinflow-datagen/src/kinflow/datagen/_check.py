"""``kinflow grippers check``: the doctor a plugin author runs first.

Each check reads the gripper the way the pipeline will use it (kinematics, the judge's MuJoCo model,
the sampler) and says ok / warn / fail with the measured number and, when it is not ok, the usual
cause. A failing check means the data generator would lose every grasp to it.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Callable

import numpy as np

from kinflow.core import GripperSpec

G = 9.81
CHECK_MASS = 0.3  # kg: the box the hand must be able to hold (the reference's squeeze test)
PAD_TOLERANCE = 2e-3  # m: geometry this far in front of a contact candidate blocks it
PENETRATION = 1e-3  # m: the closed fingers may sit this deep in the box
STRIKE = 3e-3  # m: ... and strike this deep while closing


@dataclass
class Finding:
    check: str
    status: str  # "ok", "warn" or "fail"
    detail: str
    hint: str = ""


def _spread(spec: GripperSpec, q) -> float:
    from kinflow.eval._probe import contact_points

    p = contact_points(spec, q)
    return float(np.linalg.norm(p - p.mean(axis=0), axis=1).mean())


def check_kinematics(spec: GripperSpec, *, samples: int = 64, seed: int = 0) -> list[Finding]:
    from kinflow.core import kinematics

    kin = kinematics(spec)
    rng = np.random.default_rng(seed)
    q = np.concatenate([spec.q_open[None], spec.q_closed[None], rng.uniform(spec.lower, spec.upper, (samples, spec.n_dofs))])
    T = np.asarray(kin.forward(q.astype(np.float32)), dtype=float)
    if not np.isfinite(T).all():
        return [Finding("kinematics", "fail", "forward kinematics gives NaN or infinite link poses",
                        "a joint axis of zero length, or a limit of inf in the URDF")]
    far = float(np.linalg.norm(T[..., :3, 3], axis=-1).max())
    out = [Finding("kinematics", "ok", f"{spec.n_dofs} DoF, {len(spec.links)} links, finite over {len(q)} configurations; "
                   f"farthest link {far * 1000:.0f} mm from the base")]
    if far > 1.0:
        out[0] = Finding("kinematics", "warn", f"a link lies {far:.2f} m from the base",
                         "URDF lengths are metres: a model in millimetres is 1000x too large")
    if len(spec.contacts) < 2 or spec.n_dofs == 0:
        return out
    from kinflow.eval._probe import contact_normals, contact_points

    s_open, s_closed = _spread(spec, spec.q_open), _spread(spec, spec.q_closed)
    d = contact_points(spec, spec.q_closed) - contact_points(spec, spec.q_open)
    n = contact_normals(spec, spec.q_open)
    along = (d * n).sum(axis=1) / np.maximum(np.linalg.norm(d, axis=1) * np.linalg.norm(n, axis=1), 1e-12)
    best = {link: float(max(a for c, a in zip(spec.contacts, along) if c.link == link)) for link in {c.link for c in spec.contacts}}
    sideways = sorted(link for link, a in best.items() if a <= 0.1)
    if s_closed >= 0.98 * s_open:
        out.append(Finding("closing", "fail", f"closing does not bring the contact candidates together (their spread "
                           f"{s_open * 1000:.1f} mm open, {s_closed * 1000:.1f} mm closed)",
                           "motion.open / motion.closed swapped, a joint axis pointing the wrong way, or a wrong mimic "
                           "multiplier"))
    elif sideways:
        out.append(Finding("closing", "fail", f"the pads of {', '.join(sideways)} do not move towards where they face when "
                           f"closing (best cosine of travel and pad normal {min(best[k] for k in sideways):.2f})",
                           "a joint axis pointing the wrong way, or contact normals that do not face the grasp"))
    else:
        out.append(Finding("closing", "ok", f"contact spread {s_open * 1000:.1f} mm open -> {s_closed * 1000:.1f} mm closed; "
                           "every finger's pads move towards where they face"))
    return out


def check_pads(spec: GripperSpec) -> list[Finding]:
    from kinflow.eval._probe import pad_rays

    if len(spec.contacts) < 2:
        return []
    rays = pad_rays(spec)
    blocked = [r for r in rays if r.ahead is not None and r.ahead > PAD_TOLERANCE]
    floating = [r for r in rays if r.distance is None or r.ahead < -PAD_TOLERANCE]
    out = []
    if blocked:
        r = max(blocked, key=lambda r: r.ahead)
        whose = "its own link's" if r.own else f"body '{r.body}'"
        out.append(Finding("pads clear", "fail",
                           f"{len(blocked)} of {len(rays)} contact candidates are blocked; worst: {whose} geom '{r.geom}' "
                           f"stands {r.ahead * 1000:.1f} mm in front of contact {r.index} ({r.link})",
                           "collision geometry in front of the pads: an object touches it before the pads and the "
                           "pre-grasp collides (collision_at_pregrasp); trim the box or move the contact point onto it"))
    else:
        out.append(Finding("pads clear", "ok", f"nothing in front of the {len(rays)} contact candidates at q_open"))
    if floating:
        r = floating[0]
        where = "no surface of its link behind it" if r.distance is None else f"{-r.ahead * 1000:.1f} mm in front of its surface"
        out.append(Finding("contacts on surfaces", "warn",
                           f"{len(floating)} contact candidates off their link: contact {r.index} ({r.link}) has {where}",
                           "contact points belong on the pad surfaces, normals pointing out of the finger"))
    return out


def check_close(spec: GripperSpec, *, mass: float = CHECK_MASS) -> list[Finding]:
    from kinflow.eval._probe import box_between_fingers, probe_close

    if len(spec.contacts) < 2 or spec.n_dofs == 0:
        return []
    try:
        _, _, shrunk = box_between_fingers(spec, mass=mass)
    except ValueError as exc:
        return [Finding("pre-grasp", "fail", str(exc), "collision geometry fills the space between the open fingers")]
    out = []
    if shrunk < 0.6:
        out.append(Finding("pre-grasp", "warn", f"a box between the open fingers had to shrink to {shrunk:.0%} of the "
                           "contacts' spread before nothing touched it", "geometry between the pads, or q_open too closed"))
    probe = probe_close(spec, mass=mass)
    if not probe.finite:
        return out + [Finding("close on a box", "fail", "the simulation diverged while closing",
                              "inertias near zero, very stiff gains or joints overlapping at the start")]
    if not probe.touched and probe.travel < 0.2:
        return out + [Finding("squeeze", "fail", f"the fingers moved {probe.travel:.0%} of the way to q_closed and never "
                              "reached a box between them", "the actuators are too weak for the joints' damping and "
                              "frictionloss: gain or force limit far too low (an MJCF that rescales its control: kp is "
                              "-biasprm[1], not gainprm[0])")]
    if not probe.touched:
        return out + [Finding("close on a box", "fail", "the closing fingers never reached a box between them",
                              "q_closed does not close far enough, or the contact candidates are far from the fingers")]
    touched = ", ".join(f"{b.split('/')[-1]} {f:.1f} N" for b, f in sorted(probe.force.items()))
    if probe.final > PENETRATION or probe.deepest > STRIKE:
        out.append(Finding("penetration", "fail", f"closed fingers {probe.final * 1000:.2f} mm inside the box, "
                           f"deepest {probe.deepest * 1000:.2f} mm while closing",
                           "soft contacts (sim.solref / solimp), or servos strong enough to push through"))
    else:
        out.append(Finding("penetration", "ok", f"{probe.final * 1000:.2f} mm at the end, {probe.deepest * 1000:.2f} mm "
                           "deepest while closing"))
    mu = max(spec.sim.friction[0], max((c.friction[0] for c in spec.sim.links.values() if c.friction), default=0.0), 1.0)
    capacity = mu * probe.total_force  # the most friction the squeeze can hold against
    need = mass * G
    if capacity < need:
        out.append(Finding("squeeze", "fail", f"the fingers squeeze {probe.total_force:.2f} N in all ({touched}): friction "
                           f"holds at most {capacity:.2f} N, a {mass} kg object weighs {need:.2f} N",
                           "actuator gain or force limit far too low (an MJCF that rescales its control: kp is "
                           "-biasprm[1], not gainprm[0])"))
    elif capacity < 2 * need:
        out.append(Finding("squeeze", "warn", f"{probe.total_force:.2f} N in all ({touched}): friction holds at most "
                           f"{capacity:.2f} N, less than twice the {need:.2f} N of a {mass} kg object",
                           "weak actuators: impulse and lift tests will drop most grasps"))
    else:
        out.append(Finding("squeeze", "ok", f"{touched}; holds up to {capacity / G:.1f} kg by friction"))
    return out


def check_sampler(spec: GripperSpec, *, candidates: int = 32, seed: int = 0, workers: int | None = 1) -> list[Finding]:
    from kinflow.core import ObjectSpec, PrimitiveGeom
    from kinflow.eval import reason_hint, top_reasons

    from ._gripper_frame import is_parallel_jaw
    from ._grasp_data import GraspDataConfig, object_unit

    if spec.n_dofs == 0 or candidates <= 0:
        return []
    sampler = "antipodal (1 DoF, two fingertip links)" if is_parallel_jaw(spec) else "contact matching"
    box = ObjectSpec(id="check_box", source="check", primitives=[PrimitiveGeom(kind="box", size=(0.025, 0.025, 0.025))],
                     mass=0.2)
    cfg = GraspDataConfig(seed=seed, candidates_per_object=candidates, workers=workers)
    stable, y = object_unit(spec, box, cfg)
    n, held = int(y["candidates"]), int(y["impulse_stable"])
    counts = y.get("reasons", {}).get("impulse", {})
    top = top_reasons(counts, 2)
    why = "; ".join(f"{r} {c}" for r, c in top)
    detail = f"{sampler}: {n} candidates on a 5 cm box, {held} held through the impulse test" + (f" (lost: {why})" if why else "")
    hint = reason_hint(top[0][0]) if top else ""
    if n == 0:
        return [Finding("sampler", "fail", f"{sampler}: no candidates on a 5 cm box",
                        "the sampler found no grasp: contact candidates, opening width or q_open / q_closed")]
    if held == 0:
        return [Finding("sampler", "fail", detail, hint)]
    if held < 0.2 * n:
        return [Finding("sampler", "warn", detail, hint)]
    return [Finding("sampler", "ok", detail)]


def check_gripper(spec: GripperSpec, *, candidates: int = 32, seed: int = 0,
                  on_check: Callable[[str], None] | None = None) -> list[Finding]:
    """Run every check on ``spec``; a check that raises is reported as failed, the others still run."""
    stages = (("kinematics", lambda: check_kinematics(spec, seed=seed)), ("pads", lambda: check_pads(spec)),
              ("close on a box", lambda: check_close(spec)),
              ("sampler", lambda: check_sampler(spec, candidates=candidates, seed=seed)))
    out: list[Finding] = []
    for name, run in stages:
        if on_check:
            on_check(name)
        try:
            out += run()
        except Exception as exc:  # a broken plugin must not hide the other checks
            out.append(Finding(name, "fail", f"{type(exc).__name__}: {exc}", "the gripper's model does not build or simulate"))
    return out


def as_json(spec: GripperSpec, findings: list[Finding]) -> dict:
    return {"gripper": spec.name, "version": spec.version, "source": spec.source,
            "ok": not any(f.status == "fail" for f in findings), "findings": [asdict(f) for f in findings]}
