"""MJX backend: the same schedule as the CPU backend, for one world, vmapped over grasps and jitted.

``mjx.put_model`` runs once per world; one step call site sits inside a ``jax.lax.scan`` over the
schedule's rows (with early exit: over blocks of rows, each batch slot at its own row, grasps
entering and leaving slots between blocks). The device model and data are arguments of the compiled programs, not constants
in them, so worlds of the same structure (the same geoms, bodies and joints, only sizes, masses or
poses differing — e.g. every box object of a dataset) share one program per (protocol schedule,
batch size). MJX has no noslip solver: its worlds are built with ``noslip_iterations=0`` (the CPU
backend keeps the reference's 3).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ._job import GRIPPER, SHIFTS, TABLE
from ._world import batch_bucket

_PROGRAMS: dict = {}  # structure key → jitted program, shared by worlds
_MAX_PROGRAMS = 32


def _rows(schedule):
    """A schedule's per-step inputs as device arrays, in the order ``MjxWorld._step`` reads a row."""
    _, jnp, _ = _jax()
    return (jnp.asarray(schedule.alpha, jnp.float32), jnp.asarray(schedule.lift, jnp.float32),
            jnp.asarray(schedule.force, jnp.float32), jnp.asarray(schedule.check, jnp.int32),
            jnp.asarray(schedule.save), jnp.asarray(schedule.restore))


def _grasp_args(b) -> tuple:
    """A batch's per-grasp arrays as program arguments: base pose, rotation, joints, targets, object."""
    _, jnp, _ = _jax()
    return (*(jnp.asarray(x, jnp.float32) for x in (b.base_pos, b.base_quat, b.R, b.qj, b.ctrl_grasp)),
            jnp.asarray(b.target, jnp.int32))


def _jax():
    import jax
    import jax.numpy as jnp
    from mujoco import mjx

    return jax, jnp, mjx


def _program(key, build):
    if key not in _PROGRAMS:
        if len(_PROGRAMS) >= _MAX_PROGRAMS:
            _PROGRAMS.pop(next(iter(_PROGRAMS)))
        _PROGRAMS[key] = build()
    return _PROGRAMS[key]


def _structural(m, model):
    """``m`` without the host-side fields that differ between worlds of one structure but that no
    simulation step reads: names (object ids) and, without height fields, the copy of geom_rbound
    that only height-field collisions use. They are static parts of the program cache key."""
    names = {f.name: np.zeros_like(getattr(m, f.name)) for f in dataclasses.fields(m) if f.name.startswith("name_")
             and isinstance(getattr(m, f.name), np.ndarray)}
    m = m.replace(names=b"", **names)
    if model.nhfield == 0:
        m = m.replace(_impl=m._impl.replace(geom_rbound_hfield=np.zeros_like(m._impl.geom_rbound_hfield)))
    return m


@dataclasses.dataclass
class MjxWorld:
    """A world on the device; its protocol programs are compiled once per world structure."""

    job: object
    model: object  # mujoco.MjModel
    chunk: int = 256
    block: int = 100  # schedule rows per call of the early-exit program
    steps_simulated: int = 0  # world-steps run on the device so far (padding and finished slots included)

    def __post_init__(self):
        jax, jnp, mjx = _jax()
        self.m = _structural(mjx.put_model(self.model, impl="jax"), self.model)
        self.d0 = mjx.make_data(self.m)
        self.owner = jnp.asarray(self.job.geom_owner, jnp.int32)
        j = self.job
        index = (j.base_qpos_adr, j.mocap_id, *(np.asarray(a, np.int64).tobytes() for a in
                 (j.qpos_adr, j.dof_joint, j.actuator_ids, j.object_bodies)))
        self._structure = (jax.tree_util.tree_structure(self.m), index)

    # ------------------------------------------------------------------ one world
    def _place(self, w, pos, quat, qj, ctrl):
        jax, jnp, mjx = _jax()
        j, d0 = self.job, w["d0"]
        a = j.base_qpos_adr
        qpos = d0.qpos.at[a : a + 3].set(pos).at[a + 3 : a + 7].set(quat).at[np.asarray(j.qpos_adr, np.int32)].set(qj)
        d = d0.replace(qpos=qpos, mocap_pos=d0.mocap_pos.at[j.mocap_id].set(pos),
                       mocap_quat=d0.mocap_quat.at[j.mocap_id].set(quat),
                       ctrl=d0.ctrl.at[np.asarray(j.actuator_ids, np.int32)].set(ctrl) if len(j.actuator_ids) else d0.ctrl)
        return mjx.forward(w["m"], d)

    @staticmethod
    def _owners(w, d):
        con = d._impl.contact
        g = con.geom
        return w["owner"][g[:, 0]], w["owner"][g[:, 1]], con.dist

    def _penetration(self, w, d, target):
        _, jnp, _ = _jax()
        if d._impl.contact.dist.shape[0] == 0:
            return jnp.zeros(()), jnp.array(-1, jnp.int8)
        o1, o2, dist = self._owners(w, d)
        grip = ((o1 == GRIPPER) | (o2 == GRIPPER)) & (dist < 0)
        depth = jnp.where(grip, -dist, 0.0)
        k = jnp.argmax(depth)
        other = jnp.where(o1[k] == GRIPPER, o2[k], o1[k])
        kind = jnp.where(other == TABLE, 2, jnp.where(other == target, 0, 1))
        return depth[k], jnp.where(depth[k] > 0, kind, -1).astype(jnp.int8)

    def _n_contacts(self, w, d, target):
        _, jnp, _ = _jax()
        if d._impl.contact.dist.shape[0] == 0:
            return jnp.zeros((), jnp.int32)
        o1, o2, dist = self._owners(w, d)
        hit = (((o1 == GRIPPER) & (o2 == target)) | ((o2 == GRIPPER) & (o1 == target))) & (dist < 0)
        return hit.sum()

    def _collision_one(self, w, pos, quat, R, qj, ctrl, target, shift):
        jax, jnp, _ = _jax()
        offsets = jnp.asarray(SHIFTS, jnp.float32)
        def at(off):
            d = self._place(w, pos + R @ (off * shift), quat, qj, ctrl)
            return self._penetration(w, d, target)
        return jax.vmap(at)(offsets)

    _KEYS = ("qpos", "qvel", "act", "qacc_warmstart", "time")

    def _start(self, w, pos, quat, qj, c0, target, n_checks: int):
        """A grasp placed at its pose: the state a schedule starts from, and its initial checks."""
        _, jnp, _ = _jax()
        j = self.job
        body = jnp.asarray(j.object_bodies)[target]
        d = self._place(w, pos, quat, qj, c0)
        pen0, kind0 = self._penetration(w, d, target)
        saved = {k: getattr(d, k) for k in self._KEYS}
        outs = dict(contact=jnp.zeros(n_checks, jnp.int32), unstable=jnp.zeros(n_checks, bool),
                    z=jnp.zeros(n_checks, jnp.float32), q=jnp.zeros(len(j.dof_joint), jnp.float32))
        return d, saved, outs, pen0, kind0, d.xpos[body, 2]

    def _step(self, w, d, saved, outs, row, pos, R, c0, c1, target, max_speed):
        """One schedule row applied and one physics step taken; the row's check recorded."""
        _, jnp, mjx = _jax()
        j = self.job
        body = jnp.asarray(j.object_bodies)[target]
        act = np.asarray(j.actuator_ids, np.int32)
        alpha, lift, force, check, save, restore = row
        keys = self._KEYS
        d = d.replace(**{k: jnp.where(restore, saved[k], getattr(d, k)) for k in keys})
        ctrl = d.ctrl.at[act].set(c0 + alpha * (c1 - c0)) if len(act) else d.ctrl
        d = d.replace(ctrl=ctrl, mocap_pos=d.mocap_pos.at[j.mocap_id].set(pos + jnp.array([0.0, 0.0, 1.0]) * lift),
                      xfrc_applied=jnp.zeros_like(d.xfrc_applied).at[body, :3].set(R @ force))
        d = mjx.step(w["m"], d)
        saved = {k: jnp.where(save, getattr(d, k), saved[k]) for k in keys}
        bad = (~jnp.all(jnp.isfinite(d.qpos)) | ~jnp.all(jnp.isfinite(d.qvel))
               | (jnp.max(jnp.abs(d.qvel), initial=0.0) > max_speed))
        c = jnp.maximum(check, 0)
        on = check >= 0
        n_con = self._n_contacts(w, d, target)
        outs = dict(contact=jnp.where(on, outs["contact"].at[c].set(n_con), outs["contact"]),
                    unstable=jnp.where(on, outs["unstable"].at[c].set(bad), outs["unstable"]),
                    z=jnp.where(on, outs["z"].at[c].set(d.xpos[body, 2]), outs["z"]),
                    q=jnp.where(check == 0, d.qpos[np.asarray(j.qpos_adr, np.int32)][np.asarray(j.dof_joint, np.int32)], outs["q"]))
        return d, saved, outs, on & ((n_con <= 0) | bad)

    def _dynamic_one(self, w, rows, pos, quat, R, qj, c0, c1, target, max_speed, n_checks: int):
        jax, _, _ = _jax()
        d, saved, outs, pen0, kind0, z0 = self._start(w, pos, quat, qj, c0, target, n_checks)

        def step(carry, row):
            d, saved, outs = carry
            d, saved, outs, _ = self._step(w, d, saved, outs, row, pos, R, c0, c1, target, max_speed)
            return (d, saved, outs), None

        (_, _, outs), _ = jax.lax.scan(step, (d, saved, outs), rows)
        return pen0, kind0, z0, outs

    # ------------------------------------------------------------------ batched
    def _size(self, n: int) -> int:
        """The compiled batch size for ``n`` grasps: the power of two at or above ``n``, capped by the
        chunk, so grasp sets of many sizes (one per object in data generation) share a few programs."""
        return min(self.chunk, batch_bucket(n))

    def _chunks(self, batch, fn):
        """Run ``fn(world, *grasp arrays)`` over fixed-size chunks (padded with the last grasp) and concatenate."""
        _, jnp, _ = _jax()
        n = len(batch)
        size = self._size(n)
        w = {"m": self.m, "d0": self.d0, "owner": self.owner}
        res = []
        for s in range(0, n, size):
            idx = np.minimum(np.arange(s, s + size), n - 1)
            b = batch.take(idx)
            out = fn(w, *_grasp_args(b))
            res.append(jax_to_np(out, min(size, n - s)))
        return {k: np.concatenate([r[k] for r in res]) for k in res[0]}

    def collision(self, batch, shift: float, progress=None) -> dict[str, np.ndarray]:
        jax, jnp, _ = _jax()

        def build():
            f = jax.vmap(lambda w, p, q, R, qj, c, t: self._collision_one(w, p, q, R, qj, c, t, shift),
                         in_axes=(None, 0, 0, 0, 0, 0, 0))
            return jax.jit(lambda w, *a: dict(zip(("penetration", "collision_kind"), f(w, *a))))

        key = (self._structure, "collision", self._size(len(batch)), float(shift))
        return self._chunks(batch, _program(key, build))

    def dynamic(self, batch, schedule, max_speed: float, *, early_exit: bool = False,
                reject_tol: float | None = None) -> dict[str, np.ndarray]:
        """Raw checks of a dynamic protocol for every grasp of ``batch``.

        Without ``early_exit`` every grasp runs the whole schedule in fixed chunks. With it, a fixed
        set of batch slots is stepped ``block`` rows at a time, each slot at its own row of the
        schedule: a grasp leaves its slot once its verdict is known (a failed check, or, with
        ``reject_tol``, penetration at its pose) and the next grasp takes the slot, so failing grasps
        cost only the steps up to their deciding check (plus at most one block) and no slot idles while
        grasps wait. One compiled block program serves every slot position and every phase.
        """
        if early_exit:
            return self._dynamic_queue(batch, schedule, max_speed, reject_tol)
        jax, jnp, _ = _jax()
        C = len(schedule.labels)
        rows = _rows(schedule)
        c1 = jnp.asarray(batch.ctrl_closed, jnp.float32)

        def build():
            def one(w, rows, c1, p, q, R, qj, c0, t):
                pen0, kind0, z0, o = self._dynamic_one(w, rows, p, q, R, qj, c0, c1, t, max_speed, C)
                return {"penetration0": pen0, "collision_kind": kind0, "object_z0": z0, "n_contacts": o["contact"],
                        "unstable": o["unstable"], "object_z": o["z"], "q_after_close": o["q"]}
            return jax.jit(jax.vmap(one, in_axes=(None, None, None, 0, 0, 0, 0, 0, 0)))

        key = (self._structure, "dynamic", schedule.n_steps, C, self._size(len(batch)), float(max_speed))
        f = _program(key, build)
        out = self._chunks(batch, lambda w, *a: f(w, rows, c1, *a))
        size = self._size(len(batch))
        self.steps_simulated += size * schedule.n_steps * -(-len(batch) // size)  # every chunk runs every row
        return _finish(out)

    def _dynamic_queue(self, batch, schedule, max_speed: float, reject_tol: float | None) -> dict[str, np.ndarray]:
        jax, jnp, _ = _jax()
        n, C, T, K = len(batch), len(schedule.labels), schedule.n_steps, self.block
        # slots: the power of two at or below n (capped by the chunk): none start as padding, and the
        # grasps beyond take slots as others are decided
        B = min(self.chunk, 1 << (n.bit_length() - 1))
        tables = _rows(schedule)
        c1 = jnp.asarray(batch.ctrl_closed, jnp.float32)

        def slot_of(w, p, q, R, qj, c0, t):
            d, saved, outs, pen0, kind0, z0 = self._start(w, p, q, qj, c0, t, C)
            slot = dict(d=d, saved=saved, outs=outs, t=jnp.zeros((), jnp.int32), done=jnp.zeros((), bool),
                        pos=p, R=R, c0=c0, target=t)
            return slot, {"penetration0": pen0, "collision_kind": kind0, "object_z0": z0}

        fill = jax.vmap(slot_of, in_axes=(None, 0, 0, 0, 0, 0, 0))

        def build_init():
            return jax.jit(fill)

        def build_refill():
            def refill(w, old, fresh, *a):
                new, first = fill(w, *a)
                pick = lambda x, y: jnp.where(fresh.reshape((-1,) + (1,) * (x.ndim - 1)), x, y)  # noqa: E731
                return jax.tree_util.tree_map(pick, new, old), first
            return jax.jit(refill, donate_argnums=(1,))

        def build_block():
            def one(w, tables, c1, slot):
                def body(slot, _):
                    t = slot["t"]
                    live = ~slot["done"]
                    alpha, lift, force, check, save, restore = (tab[jnp.minimum(t, T - 1)] for tab in tables)
                    # a decided or free slot is still stepped (vmap) but records, saves, restores and
                    # pushes nothing: its frozen row's force would otherwise act on its object block
                    # after block, and its results stay as they were when it was decided
                    row = (alpha, lift, jnp.where(live, force, 0.0), jnp.where(live, check, -1), save & live, restore & live)
                    d, saved, outs, failed = self._step(w, slot["d"], slot["saved"], slot["outs"], row, slot["pos"],
                                                        slot["R"], slot["c0"], c1, slot["target"], max_speed)
                    t_next = t + live.astype(jnp.int32)
                    done = slot["done"] | (live & (failed | (t_next >= T)))
                    return {**slot, "d": d, "saved": saved, "outs": outs, "t": t_next, "done": done}, None
                return jax.lax.scan(body, slot, None, length=K)[0]
            return jax.jit(jax.vmap(one, in_axes=(None, None, None, 0)), donate_argnums=(3,))

        init = _program((self._structure, "slots", C, B), build_init)
        refill = _program((self._structure, "refill", C, B), build_refill)
        block = _program((self._structure, "block", T, C, K, B, float(max_speed)), build_block)
        w = {"m": self.m, "d0": self.d0, "owner": self.owner}
        res = {"penetration0": np.zeros(n, np.float32), "collision_kind": np.zeros(n, np.int8),
               "object_z0": np.zeros(n, np.float32), "n_contacts": np.zeros((n, C), np.int32),
               "unstable": np.zeros((n, C), bool), "object_z": np.zeros((n, C), np.float32),
               "q_after_close": np.zeros((n, len(self.job.dof_joint)), np.float32)}
        owner = np.full(B, -1)  # grasp index in each slot, -1: free
        nxt, slots = 0, None
        while True:
            # fill free slots (again while grasps are rejected at their pose without being simulated)
            while nxt < n and (owner < 0).any():
                free = np.flatnonzero(owner < 0)
                take = np.arange(nxt, min(nxt + len(free), n))
                free = free[: len(take)]
                idx = np.zeros(B, np.int64)
                idx[free] = take
                args = _grasp_args(batch.take(idx))
                if slots is None:
                    slots, first = init(w, *args)
                else:
                    fresh = np.zeros(B, bool)
                    fresh[free] = True
                    slots, first = refill(w, slots, jnp.asarray(fresh), *args)
                first = {k: np.asarray(v) for k, v in first.items()}
                for k, v in first.items():
                    res[k][take] = v[free]
                owner[free] = take
                nxt += len(take)
                if reject_tol is not None:
                    owner[free[first["penetration0"][free] > reject_tol]] = -1
            live = owner >= 0
            if not live.any():
                break
            if (~live).any():  # free slots (padding, finished, rejected) are carried along, not recorded
                slots = {**slots, "done": slots["done"] | jnp.asarray(~live)}
            slots = block(w, tables, c1, slots)
            self.steps_simulated += B * K
            done = np.asarray(slots["done"]) & live
            if done.any():
                outs = {k: np.asarray(v) for k, v in slots["outs"].items()}
                g = owner[done]
                res["n_contacts"][g] = outs["contact"][done]
                res["unstable"][g] = outs["unstable"][done]
                res["object_z"][g] = outs["z"][done]
                res["q_after_close"][g] = outs["q"][done]
                owner[done] = -1
        return _finish(res)


def _finish(out: dict) -> dict:
    out["contact"] = (out["n_contacts"] > 0).astype(np.int8)
    out["n_contacts"] = out["n_contacts"].astype(np.int16)
    return out


def jax_to_np(tree: dict, n: int) -> dict[str, np.ndarray]:
    return {k: np.asarray(v)[:n] for k, v in tree.items()}
