"""Stubs of the compiled half of ventrack (the PyO3 extension). The public API is
`ventrack/__init__.py`, which checks and converts the arguments; these take C-contiguous arrays
(float64 points, uint32 cells, float32 voxels flattened with i fastest) and return Buffer
objects that numpy.asarray wraps without a copy, and JSON strings for reports."""

from os import PathLike
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np
import numpy.typing as npt

__version__: str

class Buffer:
    """An owned vector lent to numpy through the buffer protocol."""

    def __buffer__(self, flags: int) -> memoryview: ...

_Mesh = Tuple[Buffer, Buffer, Buffer, Buffer, str]

def set_threads(n: int) -> None:
    """Sets the worker threads of later calls (a pool of n threads; 0: rayon's global pool)."""

def threads() -> int:
    """The number of threads calls run on."""

def quality(points: npt.NDArray[np.float64], cells: npt.NDArray[np.uint32]) -> Tuple[Buffer, Buffer]: ...
def quality_stats(points: npt.NDArray[np.float64], cells: npt.NDArray[np.uint32]) -> str: ...
def improve(
    points: npt.NDArray[np.float64],
    cells: npt.NDArray[np.uint32],
    fixed: Optional[npt.NDArray[np.uint8]],
    method: str,
    tol: float,
) -> Tuple[Buffer, Buffer, str]: ...
def femwarp(
    points: npt.NDArray[np.float64],
    cells: npt.NDArray[np.uint32],
    boundary_ids: npt.NDArray[np.uint32],
    targets: Sequence[npt.NDArray[np.float64]],
    improve: str,
    mode: str,
    max_halvings: int,
    max_steps: int,
    rtol: float,
) -> List[Tuple[Buffer, Buffer, str]]: ...
def triangulate(
    loops: Sequence[npt.NDArray[np.float64]],
    min_angle: float,
    max_area: Optional[float],
    size: Optional[float],
    grade: float,
    regions: str,
    split_boundary: bool,
    fix_orientation: bool,
) -> _Mesh: ...
def mesh_from_mask(
    data: npt.NDArray[np.float32],
    dims: Sequence[int],
    spacing: Sequence[float],
    origin: Sequence[float],
    min_angle: float,
    max_area: Optional[float],
    size: Optional[float],
    grade: float,
    regions: str,
    split: bool,
) -> _Mesh: ...
def chan_vese(
    data: npt.NDArray[np.float32],
    dims: Sequence[int],
    mu: float,
    lambda1: float,
    lambda2: float,
    tol: float,
    max_num_iter: int,
    dt: float,
    init: Optional[npt.NDArray[np.float32]],
) -> Tuple[Buffer, Buffer, str]: ...
def track(scans: Sequence[Dict[str, Any]], config: Optional[str]) -> Dict[str, Any]: ...
def run(scenario: str | PathLike[str], out: Optional[str | PathLike[str]], force: bool) -> str: ...
