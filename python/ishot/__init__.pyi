# Type stubs of the ishot package (python/ishot/__init__.py and the compiled _ishot).
import os
from typing import Any, Optional, Sequence, Union

import numpy as np
import numpy.typing as npt

PathLike = Union[str, os.PathLike[str]]

__version__: str

class InputError(ValueError): ...
class PlaceDbError(InputError): ...

class Frame(np.ndarray):
    index: int

def decode(path: PathLike, calibration: Optional[PathLike] = ...,
           model: Optional[str] = ...) -> list[Frame]: ...
def info(path: str, calibration: Optional[str] = ..., model: Optional[str] = ...) -> dict[str, Any]: ...

class PlaceDb:
    def __init__(self, path: str) -> None: ...
    def info(self) -> dict[str, Any]: ...
    def __len__(self) -> int: ...
    @property
    def places(self) -> dict[str, npt.NDArray[Any]]: ...
    @property
    def voxels(self) -> dict[str, npt.NDArray[Any]]: ...
    @property
    def keypoints(self) -> dict[str, npt.NDArray[Any]]: ...

def build_map(clouds: Sequence[npt.ArrayLike], poses: Sequence[npt.ArrayLike], out: PathLike, *,
              place_spacing_m: float = ..., place_window_m: float = ...,
              intensity_scale: float = ..., range_m: float = ...,
              frames: Optional[Sequence[int]] = ..., times: Optional[Sequence[float]] = ...,
              threads: int = ..., source: str = ...) -> dict[str, Any]: ...

class Localizer:
    def __init__(self, db: str, model: Optional[str] = ..., intensity: Optional[str] = ..., *,
                 seed: int = ..., threads: int = ..., xi: float = ..., max_candidates: int = ...,
                 time_budget_ms: float = ..., max_slack: float = ..., min_constraint: float = ...,
                 max_free_space_violation: float = ..., competitors: int = ...,
                 search_every_scan: bool = ...) -> None: ...
    def localize(self, points: Union[npt.ArrayLike, PathLike],
                 mount: Optional[str] = ...) -> dict[str, Any]: ...
