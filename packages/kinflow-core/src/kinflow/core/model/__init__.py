"""kinflow's equivariant flow network (e3nn-jax + equinox). Not imported by ``kinflow.core``.

Features are ``e3nn.IrrepsArray`` of shape (..., C, (l_max+1)²) with irreps ``0e+1e+…``; see
``docs/model.md`` for the architecture and the frames.
"""

from ._attention import attend, attend_segments, segment_softmax
from ._config import FlowNetConfig
from ._dir_mod import DirMod, dir_mod
from ._encodings import bessel, encode_distance, encode_time, sinusoidal
from ._flow_head import FlowHead
from ._flownet import FlowNet
from ._gripper_graph import GripperGraph
from ._graph import farthest_point_sampling, knn, nearest
from ._irreps import irreps, spherical_harmonics
from ._kinematics_encoder import GripperEmbedding, KinematicsEncoder
from ._linear import MLP, EquivLinear
from ._message import EdgeAttention, MessageLayer
from ._norm import EquivFiLM, EquivLayerNorm, FeedForward, Gate
from ._scene_encoder import SceneEncoder, SceneFeatures
from ._so2_conv import SO2Conv, so2_linear
from ._tensor_field import TensorField
from ._tensor_product import FCTP
from ._wigner import edge_frame, rotate, wigner_d

__all__ = [
    "DirMod",
    "EdgeAttention",
    "EquivFiLM",
    "EquivLayerNorm",
    "EquivLinear",
    "FCTP",
    "FeedForward",
    "FlowHead",
    "FlowNet",
    "FlowNetConfig",
    "Gate",
    "GripperEmbedding",
    "GripperGraph",
    "KinematicsEncoder",
    "MLP",
    "MessageLayer",
    "SO2Conv",
    "SceneEncoder",
    "SceneFeatures",
    "TensorField",
    "attend",
    "attend_segments",
    "bessel",
    "dir_mod",
    "edge_frame",
    "encode_distance",
    "encode_time",
    "farthest_point_sampling",
    "irreps",
    "knn",
    "nearest",
    "rotate",
    "segment_softmax",
    "sinusoidal",
    "so2_linear",
    "spherical_harmonics",
    "wigner_d",
]
