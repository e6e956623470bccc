"""Triangle meshes of collision primitives (for pictures and viewers; NumPy, host side)."""

from __future__ import annotations

import numpy as np


def _sphere(r: float, n: int = 12) -> tuple[np.ndarray, np.ndarray]:
    th = np.linspace(0, np.pi, n + 1)
    ph = np.linspace(0, 2 * np.pi, 2 * n, endpoint=False)
    T, P = np.meshgrid(th, ph, indexing="ij")
    v = r * np.stack([np.sin(T) * np.cos(P), np.sin(T) * np.sin(P), np.cos(T)], -1).reshape(-1, 3)
    faces = []
    m = 2 * n
    for i in range(n):
        for j in range(m):
            a, b = i * m + j, i * m + (j + 1) % m
            c, d = (i + 1) * m + j, (i + 1) * m + (j + 1) % m
            faces += [[a, c, b], [b, c, d]]
    return v, np.asarray(faces)


def _capsule(r: float, h: float, n: int = 12) -> tuple[np.ndarray, np.ndarray]:
    v, f = _sphere(r, n if n % 2 == 0 else n + 1)
    v = v.copy()
    v[:, 2] += np.where(v[:, 2] >= 0, h, -h)
    return v, f


def _box(half: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    s = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)
    v = s * np.asarray(half)
    f = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                  [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])
    return v, f


def primitive_mesh(kind: str, size, T: np.ndarray | None = None, resolution: int = 12) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V, 3) and triangles (F, 3) of a box / sphere / capsule, transformed by ``T`` (4, 4)."""
    size = np.asarray(size, dtype=float)
    if kind == "box":
        v, f = _box(size)
    elif kind == "sphere":
        v, f = _sphere(size[0], resolution)
    elif kind == "capsule":
        v, f = _capsule(size[0], size[1], resolution)
    else:
        raise ValueError(f"primitive_mesh: unknown kind '{kind}' (box, sphere, capsule)")
    if T is not None:
        v = v @ T[:3, :3].T + T[:3, 3]
    return v, f


def gripper_meshes(spec, T_base_links: np.ndarray, link_names, T_world_base: np.ndarray | None = None):
    """Per primitive: (link, vertices, faces) of a gripper at link poses ``T_base_links`` (L, 4, 4)."""
    index = {n: i for i, n in enumerate(link_names)}
    T0 = np.eye(4) if T_world_base is None else T_world_base
    out = []
    for p in spec.primitives:
        T = T0 @ T_base_links[index[p.link]] @ p.T_link_geom
        v, f = primitive_mesh(p.kind, p.size, T)
        out.append((p.link, v, f))
    return out
