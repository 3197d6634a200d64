"""ishot: LiDAR global localization (ISHOT descriptors, keypoint voting, verification, ICP).

The compiled module ``_ishot`` does the work; this package gives it its Python shape:

* ``decode(path, calibration=None, model=None)`` -> list of :class:`Frame`, one per rotation
* ``info(path, calibration=None, model=None)`` -> dict, as ``ishot info --json``
* ``PlaceDb(path)`` -> a memory-mapped place database (``.info()``, ``.places``, ...)
* ``build_map(clouds, poses, out, **options)`` -> dict, a database from posed clouds
* ``Localizer(db, model=None, intensity=None, **options).localize(points, mount=None)`` -> dict

Bad input raises :class:`InputError` (a ``ValueError``) with the CLI's message; a damaged
database raises its subclass :class:`PlaceDbError`.
"""

from __future__ import annotations

import os
from typing import Optional, Sequence, Union

import numpy as np

from ._ishot import InputError, Localizer, PlaceDb, PlaceDbError, __version__, info
from . import _ishot

__all__ = ["Frame", "InputError", "Localizer", "PlaceDb", "PlaceDbError", "__version__",
           "build_map", "decode", "info"]

PathLike = Union[str, "os.PathLike[str]"]


class Frame(np.ndarray):
    """One sensor rotation: a structured array with the fields of ``ishot decode``'s CSV
    (x, y, z [m, x forward, y left, z up], intensity, ring, azimuth_cdeg [0.01 deg], t_ns
    [host clock], return) and the frame's ``index`` in the capture (0 = the partial first
    rotation)."""

    index: int

    def __array_finalize__(self, obj) -> None:
        self.index = getattr(obj, "index", -1)


def decode(path: PathLike, calibration: Optional[PathLike] = None,
           model: Optional[str] = None) -> list[Frame]:
    """Decodes a capture into one frame per sensor rotation, cut where the azimuth wraps (the
    partial first and last rotations are kept), as ``ishot decode`` does. ``calibration``: a
    VeloView/LidarView XML or ROS YAML laser table (default: the model's built-in one);
    ``model``: overrides the detected sensor model (e.g. ``"vlp16"``)."""
    frames = []
    for index, points in _ishot._decode(os.fspath(path),
                                        None if calibration is None else os.fspath(calibration),
                                        model):
        frame = points.view(Frame)
        frame.index = index
        frames.append(frame)
    return frames


def build_map(clouds: Sequence[np.ndarray], poses: Sequence[np.ndarray], out: PathLike, *,
              place_spacing_m: float = 5.0, place_window_m: float = 0.0,
              intensity_scale: float = 0.0, range_m: float = 40.0,
              frames: Optional[Sequence[int]] = None, times: Optional[Sequence[float]] = None,
              threads: int = 0, source: str = "python") -> dict:
    """Builds the place database of posed clouds and writes it to ``out``, as ``ishot build-map
    --clouds`` does: ``clouds`` are N x 4 arrays (x, y, z [m], intensity) in their sensor's frame,
    ``poses`` their 4 x 4 T_world_sensor. One place per cloud, or with ``place_window_m`` > 0 the
    clouds within that path distance of a centre merged, a centre every ``place_spacing_m``;
    each cloud cut at ``range_m`` around its sensor. ``intensity_scale`` 0: from the clouds.
    ``frames``: the place ids of the clouds (default their indices); ``times`` [s]. ``threads``
    0: the machine's cores. Returns the counts and the map's fit level [m^2]."""
    return _ishot._build_map(list(clouds), list(poses), os.fspath(out),
                             place_spacing_m=place_spacing_m, place_window_m=place_window_m,
                             intensity_scale=intensity_scale, range_m=range_m,
                             frames=None if frames is None else [int(f) for f in frames],
                             times=None if times is None else [float(t) for t in times],
                             threads=threads, source=source)
