"""The static token graph of one gripper: 2 pose tokens + one token per DoF, built from its spec."""

from __future__ import annotations

import dataclasses

import numpy as np

from .. import kinematics
from .._gripper_spec import GripperSpec
from .._kinematics import GripperKinematics

N_POSE = 2  # token 0 → ω, token 1 → v

# relation of receiver i to sender j in the all-to-all token graph
SELF, POSE_POSE, POSE_JOINT, JOINT_POSE, PARENT, CHILD, ANCESTOR, DESCENDANT, OTHER = range(9)
N_RELATIONS = 9


@dataclasses.dataclass(frozen=True, eq=False)
class GripperGraph:
    """Static facts the network needs about a gripper (hashable by identity, safe as a static field)."""

    name: str
    kin: GripperKinematics
    n_dofs: int
    parent: tuple[int, ...]  # parent DoF of each DoF (−1: a root joint, its parent is the base)
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    relation: np.ndarray  # (n, n) int, n = n_dofs + 2
    hops: np.ndarray  # (n, n) tree distance (base = virtual root, pose tokens sit on it)

    @property
    def n_tokens(self) -> int:
        return self.n_dofs + N_POSE

    @classmethod
    def from_spec(cls, spec: GripperSpec) -> "GripperGraph":
        tree = spec.tree
        joint_of_child = {j.child: j for j in tree.joints}
        dof_index = {n: i for i, n in enumerate(spec.dof_names)}
        parent = []
        for d in spec.dofs:
            link, p = d.parent, -1
            while link != spec.base_link and link in joint_of_child:
                j = joint_of_child[link]
                if j.name in dof_index:
                    p = dof_index[j.name]
                    break
                link = j.parent
            parent.append(p)
        D = spec.n_dofs
        depth = [0] * D
        for i in range(D):  # parents precede children? not guaranteed: resolve recursively
            k, n = i, 0
            while k >= 0:
                n, k = n + 1, parent[k]
            depth[i] = n
        anc = [set() for _ in range(D)]
        for i in range(D):
            k = parent[i]
            while k >= 0:
                anc[i].add(k)
                k = parent[k]
        n = D + N_POSE
        rel = np.full((n, n), OTHER, dtype=np.int32)
        hops = np.zeros((n, n))
        for a in range(n):
            for b in range(n):
                if a == b:
                    rel[a, b] = SELF
                elif a < N_POSE and b < N_POSE:
                    rel[a, b] = POSE_POSE
                elif a < N_POSE:
                    rel[a, b], hops[a, b] = POSE_JOINT, depth[b - N_POSE]
                elif b < N_POSE:
                    rel[a, b], hops[a, b] = JOINT_POSE, depth[a - N_POSE]
                else:
                    i, j = a - N_POSE, b - N_POSE
                    if parent[i] == j:
                        rel[a, b] = PARENT
                    elif parent[j] == i:
                        rel[a, b] = CHILD
                    elif j in anc[i]:
                        rel[a, b] = ANCESTOR
                    elif i in anc[j]:
                        rel[a, b] = DESCENDANT
                    common = (anc[i] | {i}) & (anc[j] | {j})
                    lca_depth = max((depth[c] for c in common), default=0)
                    hops[a, b] = depth[i] + depth[j] - 2 * lca_depth
        return cls(
            name=spec.name,
            kin=kinematics(spec),
            n_dofs=D,
            parent=tuple(parent),
            lower=tuple(float(x) for x in spec.lower) if D else (),
            upper=tuple(float(x) for x in spec.upper) if D else (),
            relation=rel,
            hops=hops,
        )
