# Type stubs of the native module prism._prism (python/src). The public API is the
# pure-Python modules beside this file, which call these.
from os import PathLike
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

_Path = Union[str, PathLike[str]]
_F32 = npt.NDArray[np.float32]
_I32 = npt.NDArray[np.int32]

__version__: str

def data_file(rel: str) -> Optional[str]: ...
def thread_count() -> int: ...

class Volume:
    dims: Tuple[int, int, int]
    shape: Tuple[int, int, int]
    spacing: Tuple[float, float, float]
    origin: Tuple[float, float, float]
    dtype: str
    value_range: Tuple[float, float]
    shares_numpy: bool
    is_mapped: bool
    def to_numpy(self) -> np.ndarray: ...
    def histogram(self, bins: int = 256) -> Tuple[npt.NDArray[np.uint64], npt.NDArray[np.float64]]: ...
    def classify(
        self, bins: int = 256, preset: str = "peaks", labels: bool = False
    ) -> Union[List[Dict[str, Any]], Tuple[List[Dict[str, Any]], npt.NDArray[np.uint8]]]: ...

def load(
    path: _Path,
    dims: Optional[Tuple[int, int, int]] = None,
    dtype: Optional[str] = None,
    endian: str = "little",
    spacing: Optional[Sequence[float]] = None,
    origin: Optional[Sequence[float]] = None,
    header_bytes: int = 0,
) -> Volume: ...
def from_numpy(
    array: np.ndarray, spacing: Optional[Sequence[float]] = None, origin: Optional[Sequence[float]] = None
) -> Volume: ...
def isosurface(
    volume: Union[Volume, np.ndarray], level: Optional[float] = None, normals: bool = True
) -> Tuple[_F32, _I32, Optional[_F32]]: ...
def marching_cubes(
    volume: np.ndarray,
    level: Optional[float] = None,
    *,
    spacing: Tuple[float, float, float] = (1.0, 1.0, 1.0),
    gradient_direction: str = "descent",
    step_size: int = 1,
    allow_degenerate: bool = True,
    method: str = "lewiner",
    mask: Optional[np.ndarray] = None,
) -> Tuple[_F32, _I32, _F32, _F32]: ...
def isolines(field: np.ndarray, level: Union[float, Sequence[float]]) -> List[Any]: ...
def volume_render(
    volume: Union[Volume, np.ndarray],
    method: str = "raycast",
    mode: str = "composite",
    tf: Union[str, np.ndarray, None] = None,
    camera: Optional[Dict[str, Any]] = None,
    size: Tuple[int, int] = (512, 512),
    step: Optional[float] = None,
    shade: Optional[bool] = None,
    iso_level: Optional[float] = None,
    background: Tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> _F32: ...

class AccelScene:
    structure: str
    triangle_count: int
    def __init__(self, vertices: np.ndarray, faces: np.ndarray, structure: str = "bvh") -> None: ...
    def intersect(
        self, origins: np.ndarray, directions: np.ndarray, tmin: Any = None, tmax: Any = None
    ) -> Tuple[_F32, _I32, _F32]: ...
    def occluded(
        self, origins: np.ndarray, directions: np.ndarray, tmin: Any = None, tmax: Any = None
    ) -> npt.NDArray[np.bool_]: ...

class Scene:
    name: str
    width: int
    height: int
    spp: int
    background: Tuple[float, float, float]
    triangle_count: int
    object_count: int
    light_count: int
    materials: List[str]
    def __init__(self, name: str = "scene", width: int = 256, height: int = 256) -> None: ...
    def add_material(self, name: Optional[str] = None, **properties: Any) -> int: ...
    def add_mesh(
        self,
        vertices: np.ndarray,
        faces: np.ndarray,
        material: Union[int, Dict[str, Any], None] = None,
        normals: Optional[np.ndarray] = None,
        uvs: Optional[np.ndarray] = None,
        name: str = "mesh",
    ) -> None: ...
    def add_sphere(
        self, center: Sequence[float], radius: float, material: Union[int, Dict[str, Any], None] = None, name: str = "sphere"
    ) -> None: ...
    def add_point_light(self, position: Sequence[float], intensity: Union[float, Sequence[float]]) -> None: ...
    def add_directional_light(self, direction: Sequence[float], irradiance: Union[float, Sequence[float]]) -> None: ...
    def add_spot_light(
        self,
        position: Sequence[float],
        direction: Sequence[float],
        intensity: Union[float, Sequence[float]],
        inner: float = 20.0,
        outer: float = 30.0,
    ) -> None: ...
    def set_camera(
        self,
        eye: Sequence[float],
        target: Sequence[float],
        up: Optional[Sequence[float]] = None,
        fov: float = 40.0,
        width: Optional[int] = None,
        height: Optional[int] = None,
    ) -> None: ...
    def copy(self) -> "Scene": ...

def load_scene(path_or_builtin: _Path) -> Scene: ...
def builtin_scenes() -> List[Tuple[str, str]]: ...
def render(
    scene: Scene,
    method: Optional[str] = None,
    spp: Optional[int] = None,
    width: Optional[int] = None,
    height: Optional[int] = None,
    seed: int = 0,
    max_depth: Optional[int] = None,
    sampler: Optional[str] = None,
    filter: Optional[str] = None,
    accel: str = "bvh",
    aux: bool = False,
) -> Any: ...
def radiosity_solve(scene: Scene, *args: Any) -> Dict[str, Any]: ...
def mesh_load(path: _Path) -> Dict[str, Any]: ...
def mesh_save(
    path: _Path,
    vertices: np.ndarray,
    faces: np.ndarray,
    normals: Optional[np.ndarray] = None,
    uvs: Optional[np.ndarray] = None,
    colors: Optional[np.ndarray] = None,
) -> None: ...
def image_read(path: _Path) -> _F32: ...
def image_write(path: _Path, image: np.ndarray, exposure: float = 0.0, tonemap: str = "clamp") -> None: ...
