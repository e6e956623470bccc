"""Grasp geometry read off a gripper spec (no names): fingertips, approach axis, jaw width table."""

from __future__ import annotations

import dataclasses

import numpy as np

from kinflow.core import GripperSpec, kinematics


@dataclasses.dataclass(frozen=True)
class Fingertips:
    """Contact candidates grouped by link: ``K`` fingertips with up to ``C`` candidates each."""

    link: np.ndarray  # (K,) link index
    points: np.ndarray  # (K, C, 3) local points (padded by repeating the first)
    normals: np.ndarray  # (K, C, 3) local outward normals

    @property
    def k(self) -> int:
        return int(self.link.shape[0])


def fingertips(spec: GripperSpec) -> Fingertips:
    kin = kinematics(spec)
    groups: dict[str, list] = {}
    for c in spec.contacts:
        groups.setdefault(c.link, []).append(c)
    if not groups:
        return Fingertips(np.zeros(0, int), np.zeros((0, 1, 3)), np.zeros((0, 1, 3)))
    width = max(len(g) for g in groups.values())
    pts, nrm = [], []
    for g in groups.values():
        p = [c.point for c in g] + [g[0].point] * (width - len(g))
        n = [c.normal for c in g] + [g[0].normal] * (width - len(g))
        pts.append(p)
        nrm.append(n)
    return Fingertips(np.array([kin.link_index(n) for n in groups]), np.asarray(pts, float), np.asarray(nrm, float))


def contact_centroids(spec: GripperSpec, q: np.ndarray) -> np.ndarray:
    """(K, 3) mean contact point of each fingertip in the base frame at DoF vector(s) ``q`` (…, D)."""
    ft = fingertips(spec)
    T = np.asarray(kinematics(spec).forward(np.asarray(q, dtype=float)))
    Tl = T[..., ft.link, :, :]
    local = ft.points.mean(1)
    return np.einsum("...kij,kj->...ki", Tl[..., :3, :3], local) + Tl[..., :3, 3]


def approach_axis(spec: GripperSpec) -> np.ndarray:
    """Unit vector (base frame) from the base towards the fingertips' centroid at the closed configuration."""
    c = contact_centroids(spec, spec.q_closed).mean(0)
    n = np.linalg.norm(c)
    if n < 1e-6:
        raise ValueError(f"gripper '{spec.name}': contact candidates sit at the base origin; no approach axis")
    return c / n


@dataclasses.dataclass(frozen=True)
class JawTable:
    """For a 1-DoF, two-fingertip gripper: width, centre and closing axis as functions of q."""

    q: np.ndarray  # (S,)
    width: np.ndarray  # (S,) distance between the two pad centroids
    centre: np.ndarray  # (S, 3) base frame
    axis: np.ndarray  # (S, 3) unit, from fingertip 0 to fingertip 1
    approach: np.ndarray  # (3,) unit, orthogonal to the axis at the open configuration

    def q_for_width(self, w: np.ndarray) -> np.ndarray:
        order = np.argsort(self.width)
        return np.interp(w, self.width[order], self.q[order])


def is_parallel_jaw(spec: GripperSpec) -> bool:
    return spec.n_dofs == 1 and fingertips(spec).k == 2


def jaw_table(spec: GripperSpec, samples: int = 65) -> JawTable:
    if not is_parallel_jaw(spec):
        raise ValueError(f"gripper '{spec.name}' is not a parallel jaw (needs 1 DoF and 2 fingertip links)")
    q = np.linspace(spec.lower[0], spec.upper[0], samples)
    c = contact_centroids(spec, q[:, None])  # (S, 2, 3)
    d = c[:, 1] - c[:, 0]
    width = np.linalg.norm(d, axis=-1)
    if np.ptp(width) < 1e-4:
        raise ValueError(f"gripper '{spec.name}': the jaw width does not change with its DoF")
    axis = d / np.maximum(width[:, None], 1e-9)
    centre = c.mean(1)
    a = approach_axis(spec)
    i_open = int(np.argmin(np.abs(q - spec.q_open[0])))
    a = a - axis[i_open] * (a @ axis[i_open])
    return JawTable(q, width, centre, axis, a / np.linalg.norm(a))
