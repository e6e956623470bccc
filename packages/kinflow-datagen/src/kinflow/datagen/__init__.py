"""kinflow datagen: objects, cluttered tabletop scenes and simulated point clouds.

Objects (:func:`procedural_objects`, :func:`load_objects`, :func:`load_ycb`, :func:`load_gso`,
:func:`load_mesh_folder`, :func:`mesh_object`) → scenes (:func:`generate_scene`) → point clouds
(:func:`scene_point_cloud`, :func:`partial_point_cloud`, :class:`PointCloud`) → validated grasp data
(:class:`GraspDataConfig`, :func:`run_units`; the CLI's ``kinflow datagen``).
"""

__version__ = "0.1.0"

from ._cache import cache_root, hull_cache_dir
from ._cameras import Camera, fibonacci_cameras, ring_cameras, single_camera
from ._capture import CloudConfig, partial_point_cloud, scene_point_cloud
from ._errors import DatagenError, DatagenWarning, MeshError, PointCloudError
from ._export import bundle_objects
from ._fps import (
    farthest_point_sampling,
    farthest_point_sampling_cpu,
    farthest_point_sampling_padded,
    farthest_point_sampling_reference,
    fps_bucket,
)
from ._grasp_data import GraspDataConfig, default_object_batch, object_units, run_units, unit_seed
from ._geometry import collision_meshes, object_mass, object_volume, primitive_mesh, visual_mesh
from ._hulls import CoacdConfig, HullSet, convex_decomposition
from ._meshes import MAX_HULL_VERTICES, MeshReport, check_mesh, load_mesh, simplify_hull
from ._objects import detect_source, load_gso, load_mesh_folder, load_objects, load_ycb, mesh_object
from ._pointcloud import PointCloud
from ._procedural import KINDS, MATERIALS, procedural_objects
from ._raycast import DepthImage, SceneGeometry, render_depth
from ._render import render_scene
from ._scenes import SceneConfig, generate_scene, scene_seed

__all__ = [
    "KINDS",
    "MATERIALS",
    "MAX_HULL_VERTICES",
    "Camera",
    "CloudConfig",
    "CoacdConfig",
    "DatagenError",
    "DatagenWarning",
    "GraspDataConfig",
    "DepthImage",
    "HullSet",
    "MeshError",
    "MeshReport",
    "PointCloud",
    "PointCloudError",
    "SceneConfig",
    "SceneGeometry",
    "bundle_objects",
    "cache_root",
    "check_mesh",
    "collision_meshes",
    "convex_decomposition",
    "default_object_batch",
    "detect_source",
    "farthest_point_sampling",
    "farthest_point_sampling_cpu",
    "farthest_point_sampling_padded",
    "farthest_point_sampling_reference",
    "fibonacci_cameras",
    "fps_bucket",
    "generate_scene",
    "hull_cache_dir",
    "load_gso",
    "load_mesh",
    "load_mesh_folder",
    "load_objects",
    "load_ycb",
    "mesh_object",
    "object_mass",
    "object_units",
    "object_volume",
    "partial_point_cloud",
    "primitive_mesh",
    "procedural_objects",
    "render_depth",
    "render_scene",
    "ring_cameras",
    "run_units",
    "scene_point_cloud",
    "scene_seed",
    "simplify_hull",
    "single_camera",
    "unit_seed",
    "visual_mesh",
]
