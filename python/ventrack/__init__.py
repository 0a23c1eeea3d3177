"""Python bindings of ventrack: brain ventricle tracking with level sets, FEMWARP mesh warping and
mesh quality improvement, in 2D (triangles) and 3D (tetrahedra).

Arrays go in and come out as numpy arrays: points ``(n, 2)`` or ``(n, 3)`` float64 (the number of
columns picks 2D or 3D), cells ``(m, 3)`` or ``(m, 4)`` integer vertex indices. Inputs that are
already C-contiguous with the right dtype are read in place; outputs are numpy arrays over the
library's own vectors (no copy). Bad input raises ``ValueError`` (the command line's exit code 2)
naming the argument or with the command line's message; a failure at run time (a limit hit, a
solver failing) raises ``RuntimeError``. Long calls release the GIL; ``femwarp`` and ``track``
stop on Ctrl-C between steps. ``set_threads(n)`` sets the worker threads (or set
``RAYON_NUM_THREADS`` before the first call).

Images are indexed ``[i, j]`` or ``[i, j, k]`` (voxel axes first, as nibabel's ``get_fdata()``),
with ``spacing`` in the same order.
"""

from __future__ import annotations

import json
import math
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np

from . import _ventrack
from ._ventrack import set_threads, threads

__version__ = _ventrack.__version__

__all__ = [
    "Mesh",
    "quality",
    "quality_stats",
    "improve",
    "femwarp",
    "mesh_from_mask",
    "triangulate",
    "chan_vese",
    "track",
    "run",
    "set_threads",
    "threads",
    "to_meshio",
    "from_meshio",
    "to_pyvista",
    "from_pyvista",
]


class Mesh:
    """A simplicial mesh: ``points`` (n, D), ``cells`` (m, D + 1), ``regions`` per cell and
    ``boundary_id`` per point (0 interior, k >= 1 the boundary component; these are prescribed)."""

    def __init__(self, points, cells, regions=None, boundary_id=None):
        self.points = points
        self.cells = cells
        self.regions = regions
        self.boundary_id = boundary_id

    @property
    def dim(self) -> int:
        return int(self.points.shape[1])

    def __repr__(self) -> str:
        return f"Mesh({self.dim}D, {len(self.points)} points, {len(self.cells)} cells)"

    def to_meshio(self):
        return to_meshio(self)

    def to_pyvista(self):
        return to_pyvista(self)


# ---------------------------------------------------------------------------------------------
# Argument checks: every array is checked here and named; the library checks again.


def _array(name: str, a: Any) -> np.ndarray:
    try:
        return np.asarray(a)
    except Exception as e:  # ragged lists and the like
        raise ValueError(f"{name}: not an array ({e})") from None


def _points(a: Any, name: str = "points", dims: Sequence[int] = (2, 3)) -> np.ndarray:
    arr = _array(name, a)
    if arr.dtype.kind not in "fiu" or arr.dtype.kind == "b":
        raise ValueError(f"{name} must hold real numbers, got dtype {arr.dtype}")
    if arr.ndim != 2 or arr.shape[1] not in dims:
        want = " or ".join(f"(n, {d})" for d in dims)
        raise ValueError(f"{name} must have shape {want}, got {arr.shape}")
    arr = np.ascontiguousarray(arr, dtype=np.float64)
    if not np.isfinite(arr).all():
        bad = int(np.argwhere(~np.isfinite(arr))[0][0])
        raise ValueError(f"{name}: row {bad} is not finite")
    return arr


def _indices(a: Any, name: str, n: int, columns: Optional[int]) -> np.ndarray:
    arr = _array(name, a)
    if arr.dtype.kind not in "iu":
        raise ValueError(f"{name} must hold integers, got dtype {arr.dtype}")
    if columns is None:
        if arr.ndim != 1:
            raise ValueError(f"{name} must be one-dimensional, got shape {arr.shape}")
    elif arr.ndim != 2 or arr.shape[1] != columns:
        raise ValueError(f"{name} must have shape (m, {columns}), got {arr.shape}")
    if arr.size and (arr.min() < 0 or arr.max() >= n):
        bad = arr.min() if arr.min() < 0 else arr.max()
        raise ValueError(f"{name}: index {int(bad)} is out of range for {n} points")
    return np.ascontiguousarray(arr, dtype=np.uint32)


def _mesh_args(points: Any, cells: Any) -> Tuple[np.ndarray, np.ndarray]:
    p = _points(points)
    c = _indices(cells, "cells", len(p), p.shape[1] + 1)
    return p, c


def _volume(a: Any, name: str, dims: Sequence[int] = (2, 3)) -> Tuple[np.ndarray, List[int]]:
    arr = _array(name, a)
    if arr.dtype.kind not in "fiub":
        raise ValueError(f"{name} must hold real numbers, got dtype {arr.dtype}")
    if arr.ndim not in dims:
        raise ValueError(f"{name} must be a 2D or 3D array, got shape {arr.shape}")
    if arr.size == 0:
        raise ValueError(f"{name} is empty")
    f = np.asfortranarray(arr, dtype=np.float32)
    if not np.isfinite(f).all():
        raise ValueError(f"{name} has non-finite values")
    shape = list(f.shape) + [1] * (3 - f.ndim)
    return f.ravel(order="F"), shape


def _triple(v: Any, name: str, ndim: int, default: float) -> List[float]:
    if v is None:
        return [default] * 3
    if np.isscalar(v):
        vals = [float(v)] * ndim
    else:
        vals = [float(x) for x in v]
    if len(vals) != ndim:
        raise ValueError(f"{name} must have {ndim} values, got {len(vals)}")
    if not all(math.isfinite(x) for x in vals):
        raise ValueError(f"{name} must be finite, got {vals}")
    return vals + [default] * (3 - ndim)


def _spacing(v: Any, ndim: int) -> List[float]:
    s = _triple(v, "spacing", ndim, 1.0)
    if any(x <= 0 for x in s):
        raise ValueError(f"spacing must be positive, got {s[:ndim]}")
    return s


def _number(v: Any, name: str, positive: bool = False) -> float:
    try:
        x = float(v)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {v!r}") from None
    if not math.isfinite(x) or (positive and x <= 0):
        raise ValueError(f"{name} must be a {'positive' if positive else 'finite'} number, got {v!r}")
    return x


def _count(v: Any, name: str) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 0:
        raise ValueError(f"{name} must be a non-negative integer, got {v!r}")
    return int(v)


def _mesh_result(t) -> Tuple[Mesh, Dict[str, Any]]:
    points, cells, regions, bid, report = t
    m = Mesh(
        np.asarray(points),
        np.asarray(cells),
        np.asarray(regions).astype(np.int32),
        np.asarray(bid).astype(np.uint32),
    )
    return m, json.loads(report)


# ---------------------------------------------------------------------------------------------
# Quality


def quality(points: Any, cells: Any) -> np.ndarray:
    """The inverse mean ratio of every cell (1 for an equilateral cell; from |det| for inverted
    cells), as ``ventrack quality --write`` stores it in ``inverse_mean_ratio``."""
    p, c = _mesh_args(points, cells)
    q, _inverted = _ventrack.quality(p, c)
    return np.asarray(q)


def quality_stats(points: Any, cells: Any) -> Dict[str, Any]:
    """The statistics of ``ventrack quality --json`` (its ``stats``): cells, inverted, min, avg,
    rms, max, std, histogram, min_angle, max_angle."""
    p, c = _mesh_args(points, cells)
    return json.loads(_ventrack.quality_stats(p, c))


def improve(
    points: Any,
    cells: Any,
    fixed: Any = None,
    method: str = "all",
    tol: float = 1e-6,
) -> Tuple[np.ndarray, Dict[str, Any]]:
    """Mesh quality improvement as ``ventrack improve``: ``method`` is newton (feasible Newton),
    ps (worst-cell pattern search), untangle, or all (the default, as on the command line and in
    a scenario's ``[improve]``). ``fixed`` is one flag per point (booleans or 0/1, as
    the ``fixed`` array of a mesh file) for the vertices that stay; without it the boundary stays. Returns the new points and
    the report (stages that ran, time, quality after)."""
    p, c = _mesh_args(points, cells)
    f = None
    if fixed is not None:
        arr = _array("fixed", fixed)
        if arr.dtype.kind not in "biuf" or arr.shape != (len(p),):
            raise ValueError(f"fixed must have one flag per point, shape ({len(p)},), got shape "
                             f"{arr.shape} and dtype {arr.dtype}")
        if not np.isin(arr, (0, 1)).all():
            raise ValueError("fixed must hold flags (0 or 1, or booleans)")
        f = np.ascontiguousarray(arr != 0, dtype=np.uint8)
    if not isinstance(method, str):
        raise ValueError(f"method must be a string, got {method!r}")
    tol = _number(tol, "tol", positive=True)
    new, _cells, report = _ventrack.improve(p, c, f, method, tol)
    return np.asarray(new), json.loads(report)


# ---------------------------------------------------------------------------------------------
# FEMWARP


def femwarp(
    points: Any,
    cells: Any,
    boundary_ids: Any,
    targets: Any,
    improve: str = "none",
    mode: str = "small-step",
    max_halvings: int = 20,
    max_steps: int = 200,
    rtol: float = 1e-10,
    deformed: bool = False,
) -> List[Tuple[np.ndarray, Dict[str, Any]]]:
    """FEMWARP with Algorithm 1's step control, as ``ventrack warp``. ``boundary_ids`` are the
    prescribed vertices; ``targets`` a ``(k, D)`` array of their positions (in the order of
    ``boundary_ids``), or a list of such arrays for a schedule through several targets.
    ``improve`` is the quality improvement after each step (none, newton, ps, untangle, all),
    ``mode`` small-step (re-assemble at each step) or fixed. Returns every accepted step as
    (points after the improvement, step dict: step, target, from, to, fraction, halvings,
    inverted_full_step, solve_iterations, deformed and improved quality). With ``deformed``,
    the dict also holds ``deformed_points`` (straight out of FEMWARP)."""
    p, c = _mesh_args(points, cells)
    d = p.shape[1]
    ids = _indices(boundary_ids, "boundary_ids", len(p), None)
    if isinstance(targets, (list, tuple)) and len(targets) and _array("targets", targets[0]).ndim == 2:
        ts = [_points(t, f"targets[{k}]", (d,)) for k, t in enumerate(targets)]
    else:
        ts = [_points(targets, "targets", (d,))]
    for k, t in enumerate(ts):
        if len(t) != len(ids):
            raise ValueError(f"targets[{k}] has {len(t)} rows for {len(ids)} boundary_ids")
    for name, v in (("improve", improve), ("mode", mode)):
        if not isinstance(v, str):
            raise ValueError(f"{name} must be a string, got {v!r}")
    max_halvings = _count(max_halvings, "max_halvings")
    max_steps = _count(max_steps, "max_steps")
    rtol = _number(rtol, "rtol", positive=True)
    steps = _ventrack.femwarp(p, c, ids, ts, improve, mode, max_halvings, max_steps, rtol)
    out = []
    for improved, raw, info in steps:
        info = json.loads(info)
        if deformed:
            info["deformed_points"] = np.asarray(raw)
        out.append((np.asarray(improved), info))
    return out


# ---------------------------------------------------------------------------------------------
# Meshing and segmentation


def mesh_from_mask(
    mask: Any,
    spacing: Any = None,
    origin: Any = None,
    min_angle: float = 30.0,
    max_area: Optional[float] = None,
    size: Optional[float] = None,
    grade: float = 0.0,
    regions: str = "holes",
    split: bool = True,
) -> Tuple[Mesh, Dict[str, Any]]:
    """The mesh of a mask's nonzero voxels, as ``ventrack mesh --boundary MASK``: a 2D array (or a
    3D one with a single slice) gives triangles (marching squares, then constrained Delaunay with
    ``min_angle``, ``max_area`` or ``size``, ``grade``); a volume gives tetrahedra by isosurface
    stuffing with lattice spacing ``size`` (default twice the smallest voxel size; a volume with
    negative values is a level set, negative inside). Returns the mesh and the report."""
    data, dims = _volume(mask, "mask")
    ndim = 2 if dims[2] == 1 else 3
    sp = _spacing(spacing, ndim)
    org = _triple(origin, "origin", ndim, 0.0)
    min_angle = _number(min_angle, "min_angle")
    max_area = None if max_area is None else _number(max_area, "max_area", positive=True)
    size = None if size is None else _number(size, "size", positive=True)
    grade = _number(grade, "grade")
    return _mesh_result(
        _ventrack.mesh_from_mask(data, dims, sp, org, min_angle, max_area, size, grade, regions, bool(split))
    )


def triangulate(
    loops: Any,
    min_angle: float = 30.0,
    max_area: Optional[float] = None,
    size: Optional[float] = None,
    grade: float = 0.0,
    regions: str = "holes",
    split_boundary: bool = False,
    fix_orientation: bool = False,
) -> Tuple[Mesh, Dict[str, Any]]:
    """Constrained Delaunay triangles from closed loops (a list of ``(n, 2)`` arrays; outer
    boundaries counter-clockwise, ventricles clockwise, or any with ``fix_orientation``), refined
    to ``min_angle`` degrees and ``max_area`` (or the edge length ``size``). The loops' points are
    the first points of the mesh, in order."""
    if isinstance(loops, np.ndarray) and loops.ndim == 2:
        loops = [loops]
    if not isinstance(loops, (list, tuple)) or not loops:
        raise ValueError("loops must be a non-empty list of (n, 2) arrays")
    ls = [_points(l, f"loops[{k}]", (2,)) for k, l in enumerate(loops)]
    min_angle = _number(min_angle, "min_angle")
    max_area = None if max_area is None else _number(max_area, "max_area", positive=True)
    size = None if size is None else _number(size, "size", positive=True)
    grade = _number(grade, "grade")
    return _mesh_result(
        _ventrack.triangulate(ls, min_angle, max_area, size, grade, regions, bool(split_boundary),
                              bool(fix_orientation))
    )


def chan_vese(
    image: Any,
    mu: float = 0.25,
    lambda1: float = 1.0,
    lambda2: float = 1.0,
    tol: float = 1e-3,
    max_num_iter: int = 500,
    dt: float = 0.5,
    init_level_set: Any = "checkerboard",
    extended_output: bool = False,
):
    """Chan-Vese segmentation with scikit-image's parameters and defaults
    (``skimage.segmentation.chan_vese``; ``nu = 0`` and ``epsilon = 1`` as there). 2D or 3D.
    ``init_level_set`` is 'checkerboard' or an array (scikit-image's sign: positive inside).
    Returns the boolean segmentation; with ``extended_output`` also the final level set
    (scikit-image's sign) and a dict (iterations, converged, c1, c2)."""
    data, dims = _volume(image, "image")
    init = None
    if isinstance(init_level_set, str):
        if init_level_set != "checkerboard":
            raise ValueError(
                f"init_level_set must be 'checkerboard' or an array, got {init_level_set!r}")
    else:
        ls, ldims = _volume(init_level_set, "init_level_set")
        if ldims != dims:
            raise ValueError(f"init_level_set has shape {np.shape(init_level_set)}, the image {np.shape(image)}")
        init = np.ascontiguousarray(-ls)
    mask, phi, info = _ventrack.chan_vese(
        data, dims, _number(mu, "mu"), _number(lambda1, "lambda1"), _number(lambda2, "lambda2"),
        _number(tol, "tol"), _count(max_num_iter, "max_num_iter"), _number(dt, "dt"), init)
    shape = np.shape(image)
    seg = np.asarray(mask).reshape(shape, order="F") > 0.5
    if not extended_output:
        return seg
    level = -np.asarray(phi).reshape(shape, order="F")
    return seg, level, json.loads(info)


# ---------------------------------------------------------------------------------------------
# The pipeline

_SCAN_KEYS = ("image", "time", "spacing", "origin", "direction", "threshold", "above", "seeds", "keep",
              "follow", "brain_threshold", "filter", "truth", "name")


def _scan(k: int, s: Any) -> Dict[str, Any]:
    if not isinstance(s, dict):
        s = {key: getattr(s, key) for key in _SCAN_KEYS if hasattr(s, key)}
    unknown = set(s) - set(_SCAN_KEYS)
    if unknown:
        raise ValueError(f"scans[{k}]: unknown keys {sorted(unknown)} (known: {', '.join(_SCAN_KEYS)})")
    if "image" not in s or "time" not in s:
        raise ValueError(f"scans[{k}] needs 'image' and 'time'")
    data, dims = _volume(s["image"], f"scans[{k}]['image']")
    ndim = 2 if dims[2] == 1 else 3
    out = dict(s)
    out.update(image=data, dims=dims, time=_number(s["time"], f"scans[{k}]['time']"),
               spacing=_spacing(s.get("spacing"), ndim),
               origin=_triple(s.get("origin"), "origin", ndim, 0.0),
               direction=_direction(s.get("direction"), f"scans[{k}]['direction']"))
    if s.get("truth") is not None:
        t, tdims = _volume(s["truth"], f"scans[{k}]['truth']")
        if tdims != dims:
            raise ValueError(f"scans[{k}]['truth'] has shape {np.shape(s['truth'])}, the image {np.shape(s['image'])}")
        out["truth"] = t
    if s.get("seeds") is not None:
        out["seeds"] = [[int(x) for x in seed] for seed in s["seeds"]]
    return out


def _direction(d: Any, name: str) -> List[float]:
    if d is None:
        return [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    a = np.asarray(d, dtype=np.float64)
    if a.shape not in ((2, 2), (3, 3)) or not np.isfinite(a).all():
        raise ValueError(f"{name} must be a finite 2x2 or 3x3 matrix, got shape {a.shape}")
    m = np.eye(3)
    m[: a.shape[0], : a.shape[1]] = a
    return [float(x) for x in m.ravel()]


def track(scans: Sequence[Any], config: Optional[Dict[str, Any]] = None) -> Dict[str, Any]:
    """The whole pipeline in memory (``ventrack::pipeline::track``): ``scans`` are dicts (or
    objects) with ``image`` (2D or 3D array), ``time`` and optionally ``spacing``, ``origin``,
    ``direction`` (the voxel axes' directions as matrix columns, as a NIfTI affine's rotation;
    identity by default), ``threshold``, ``above``, ``seeds``, ``keep``, ``follow``, ``brain_threshold``, ``filter``,
    ``truth``, ``name``; ``config`` a dict of the scenario's sections (boundary, mesh, warp, improve,
    registration). Returns ``meshes`` (a Mesh per time), ``boundaries`` ((points, facets) per
    time), ``steps`` ((time, points) per accepted step), ``record`` (times with volumes and
    areas, steps, quality) and ``notes`` (the log)."""
    if not isinstance(scans, (list, tuple)) or not scans:
        raise ValueError("scans must be a non-empty list")
    norm = [_scan(k, s) for k, s in enumerate(scans)]
    cfg = None if config is None else json.dumps(config)
    r = _ventrack.track(norm, cfg)
    meshes = [Mesh(np.asarray(p), np.asarray(c), np.asarray(reg).astype(np.int32),
                   np.asarray(b).astype(np.uint32)) for p, c, reg, b in r["meshes"]]
    return {
        "meshes": meshes,
        "boundaries": [(np.asarray(p), np.asarray(f)) for p, f in r["boundaries"]],
        "steps": [(t, np.asarray(p)) for t, p in r["steps"]],
        "record": json.loads(r["record"]),
        "notes": list(r["notes"]),
    }


def run(scenario_path: Any, out: Any = None, force: bool = False) -> Dict[str, Any]:
    """Runs a scenario file as ``ventrack run SCENARIO [--out OUT] [--force]``; returns the
    summary (out, dim, steps, initial and last quality)."""
    import os

    path = os.fspath(scenario_path)
    o = None if out is None else os.fspath(out)
    return json.loads(_ventrack.run(path, o, bool(force)))


# ---------------------------------------------------------------------------------------------
# meshio and pyvista (optional)

_MESHIO_CELL = {2: "triangle", 3: "tetra"}


def to_meshio(mesh: Mesh):
    """A ``meshio.Mesh`` (points padded to 3D for triangles' files, cell data ``region``, point
    data ``boundary_id``)."""
    import meshio

    cell_data = {} if mesh.regions is None else {"region": [np.asarray(mesh.regions)]}
    point_data = {} if mesh.boundary_id is None else {"boundary_id": np.asarray(mesh.boundary_id)}
    return meshio.Mesh(mesh.points, [(_MESHIO_CELL[mesh.dim], mesh.cells)],
                       point_data=point_data, cell_data=cell_data)


def from_meshio(m) -> Mesh:
    """A Mesh from a ``meshio.Mesh`` of triangles (z = 0 dropped) or tetrahedra; its ``fixed`` or
    ``boundary_id`` point data becomes ``boundary_id``."""
    kinds = {b.type for b in m.cells}
    if "tetra" in kinds:
        cells, d = m.get_cells_type("tetra"), 3
    elif "triangle" in kinds:
        cells, d = m.get_cells_type("triangle"), 2
    else:
        raise ValueError(f"mesh holds no triangles or tetrahedra (cell types {sorted(kinds)})")
    pts = np.asarray(m.points, dtype=np.float64)
    if d == 2 and pts.shape[1] == 3:
        if np.any(pts[:, 2] != 0):
            raise ValueError("triangle mesh is not planar (2D meshes need z = 0)")
        pts = pts[:, :2]
    bid = m.point_data.get("boundary_id", m.point_data.get("fixed"))
    regions = None
    if "region" in m.cell_data:
        regions = np.concatenate([np.asarray(r) for r, b in zip(m.cell_data["region"], m.cells)
                                  if b.type == _MESHIO_CELL[d]])
    return Mesh(np.ascontiguousarray(pts), np.asarray(cells), regions,
                None if bid is None else np.asarray(bid).astype(np.uint32))


def to_pyvista(mesh: Mesh):
    """A ``pyvista.UnstructuredGrid`` (cell data ``region``, point data ``boundary_id``)."""
    import pyvista as pv

    pts = mesh.points
    if mesh.dim == 2:
        pts = np.column_stack([pts, np.zeros(len(pts))])
    kind = pv.CellType.TRIANGLE if mesh.dim == 2 else pv.CellType.TETRA
    n = mesh.cells.shape[1]
    cells = np.column_stack([np.full(len(mesh.cells), n), mesh.cells]).astype(np.int64).ravel()
    grid = pv.UnstructuredGrid(cells, np.full(len(mesh.cells), kind, dtype=np.uint8), pts)
    if mesh.regions is not None:
        grid.cell_data["region"] = np.asarray(mesh.regions)
    if mesh.boundary_id is not None:
        grid.point_data["boundary_id"] = np.asarray(mesh.boundary_id)
    return grid


def from_pyvista(grid) -> Mesh:
    """A Mesh from a ``pyvista.UnstructuredGrid`` of triangles (z = 0 dropped) or tetrahedra."""
    import pyvista as pv

    cd = grid.cells_dict
    if pv.CellType.TETRA in cd:
        cells, d = cd[pv.CellType.TETRA], 3
    elif pv.CellType.TRIANGLE in cd:
        cells, d = cd[pv.CellType.TRIANGLE], 2
    else:
        raise ValueError("grid holds no triangles or tetrahedra")
    pts = np.asarray(grid.points, dtype=np.float64)
    if d == 2:
        pts = pts[:, :2]
    bid = grid.point_data.get("boundary_id", grid.point_data.get("fixed"))
    reg = grid.cell_data.get("region")
    return Mesh(np.ascontiguousarray(pts), np.asarray(cells), None if reg is None else np.asarray(reg),
                None if bid is None else np.asarray(bid).astype(np.uint32))
