"""Typed face of postgrasp: choose robot grasps by what happens after the grasp."""

from os import PathLike
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

_Path = Union[str, PathLike]
_Array = npt.ArrayLike
_Obstacle = Dict[str, Any]

def sweep(
    scene: _Path,
    backend: str = ...,
    emit_joints: bool = ...,
    profile: bool = ...,
    no_timing: bool = ...,
    grasps: Optional[Tuple[int, int]] = ...,
) -> Dict[str, Any]:
    """The `postgrasp sweep --json` document of a scene file."""

def grasp_count(scene: _Path) -> int: ...

class Live:
    """Live re-scoring: IK once, then `score` per frame with only the obstacles moved."""

    def __init__(
        self,
        scene: Union[_Path, "Robot"],
        trajectory: Optional[_Array] = ...,
        grasps: Optional[_Array] = ...,
        obstacles: Sequence[_Obstacle] = ...,
        delta: float = ...,
        backend: str = ...,
        branches: Optional[int] = ...,
        allowed_contacts: Sequence[Tuple[Union[str, Sequence[str]], str]] = ...,
        allowed_self_contacts: Sequence[Sequence[str]] = ...,
        approach: Union[None, float, Mapping[str, float]] = ...,
        retreat: Union[None, float, Mapping[str, float]] = ...,
        object: Optional[_Obstacle] = ...,
    ) -> None: ...
    def score(
        self,
        obstacles: Union[Mapping[str, Any], Sequence[_Obstacle]],
        t: Optional[float] = ...,
    ) -> Tuple[np.ndarray, Optional[int], Dict[str, Any]]: ...

class Grasps:
    """Grasps of an object (object frame)."""

    poses: np.ndarray  # (N, 4, 4) object_from_tcp
    width: np.ndarray  # (N,) m
    quality: np.ndarray  # (N,) the friction each needs
    contacts: np.ndarray  # (N, 2, 3) m
    document: Dict[str, Any]

def grasps(
    object: _Path,
    count: int = ...,
    friction: float = ...,
    seed: int = ...,
    roll_steps: int = ...,
    scale: float = ...,
    robot: Optional[_Path] = ...,
    tcp: str = ...,
    hand: Optional[str] = ...,
    method: str = ...,
    demo: Optional[_Path] = ...,
    model: Optional[_Path] = ...,
    view: Optional[Sequence[float]] = ...,
    gripper: Union[None, _Path, Mapping[str, Any]] = ...,
) -> Grasps: ...
def fk(urdf: _Path, base: str, tip: str, q: _Array) -> np.ndarray:
    """The tip pose (4, 4) in the base frame."""

def ik(
    urdf: _Path,
    base: str,
    tip: str,
    pose: _Array,
    seed: Optional[_Array] = ...,
    mode: str = ...,
    tolerance: float = ...,
    restarts: int = ...,
    rng_seed: int = ...,
) -> Dict[str, Any]:
    """The `postgrasp ik --json` document, `q` as an array."""

def wxyz_to_xyzw(q: _Array) -> np.ndarray: ...

class Robot:
    urdf: str
    base: Optional[str]
    tip: Optional[str]
    group: Optional[str]
    package_paths: List[str]
    srdf: Optional[str]
    world_from_base: np.ndarray
    def __init__(
        self,
        urdf: _Path,
        base: Optional[str] = ...,
        tip: Optional[str] = ...,
        world_from_base: Optional[_Array] = ...,
        package_paths: Sequence[_Path] = ...,
        srdf: Optional[_Path] = ...,
        group: Optional[str] = ...,
    ) -> None: ...

def box(
    centre: Sequence[float],
    size: Sequence[float],
    rpy: Sequence[float] = ...,
    name: Optional[str] = ...,
) -> _Obstacle: ...
def planes(P: _Array, name: Optional[str] = ...) -> _Obstacle: ...
def mesh(
    source: Any,
    faces: Optional[_Array] = ...,
    pose: Optional[_Array] = ...,
    name: Optional[str] = ...,
    scale: float = ...,
) -> _Obstacle:
    """A file, (vertices, faces) arrays, or a mesh object: trimesh's (.vertices,
    .faces), Open3D's (.vertices, .triangles; or tensor .vertex.positions,
    .triangle.indices)."""

def cloud(
    source: Any,
    voxel: float,
    pose: Optional[_Array] = ...,
    name: Optional[str] = ...,
) -> _Obstacle:
    """A file, (M, 3) points (NumPy, a tensor) or a cloud object: anything with
    .points (Open3D's PointCloud), or Open3D's tensor cloud (.point.positions)."""

def hull(points: _Array, name: Optional[str] = ...) -> _Obstacle: ...
def sphere(centre: Sequence[float], radius: float, name: Optional[str] = ...) -> _Obstacle: ...
def cylinder(
    radius: float, length: float, pose: Optional[_Array] = ..., name: Optional[str] = ...
) -> _Obstacle: ...
def capsule(
    radius: float, length: float, pose: Optional[_Array] = ..., name: Optional[str] = ...
) -> _Obstacle: ...
def world(path: _Path, pose: Optional[_Array] = ..., name: Optional[str] = ...) -> _Obstacle:
    """A cuRobo world YAML or a MoveIt .scene."""

def environment(path: _Path, pose: Optional[_Array] = ..., name: Optional[str] = ...) -> _Obstacle:
    """A URDF environment."""

def contact_graspnet(path: _Path, allow_pickle: bool = ...) -> Dict[str, np.ndarray]:
    """Contact-GraspNet's pickled predictions as plain arrays (only with allow_pickle=True)."""

class Result:
    """Per grasp (N,), as `pg.score` returns it."""

    cost: np.ndarray
    feasible: np.ndarray
    collision_free: np.ndarray
    min_clearance: np.ndarray
    reasons: List[Optional[str]]
    best: Optional[int]
    ranking: List[int]
    joints: Optional[np.ndarray]
    report: Dict[str, Any]
    poses: np.ndarray
    best_pose: Optional[np.ndarray]

def pose_matrix(v: Sequence[float]) -> np.ndarray:
    """The report's [x, y, z, qx, qy, qz, qw] as a (4, 4) matrix."""

def score(
    robot: Robot,
    trajectory: _Array,
    grasps: _Array,
    obstacles: Sequence[_Obstacle] = ...,
    delta: float = ...,
    backend: str = ...,
    emit_joints: bool = ...,
    branches: Optional[int] = ...,
    allowed_contacts: Sequence[Tuple[Union[str, Sequence[str]], str]] = ...,
    allowed_self_contacts: Sequence[Sequence[str]] = ...,
    approach: Union[None, float, Mapping[str, float]] = ...,
    retreat: Union[None, float, Mapping[str, float]] = ...,
    object: Optional[_Obstacle] = ...,
) -> Result: ...
