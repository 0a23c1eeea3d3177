#!/usr/bin/env python3
"""Cross-check ventrack's I/O and inverse mean ratio against VTK 9.7, meshio and pyvista.

Builds random valid 2D and 3D meshes, slivers and near-degenerate cells (>= 100k cells in
total), writes them with VTK's XML writer in several encodings (appended raw, appended base64 +
zlib, inline binary) and with meshio, runs `ventrack convert IN OUT.vtu --quality` on each, then:
  * reads OUT.vtu with VTK's XML reader and with meshio: points and cells must equal the input
    exactly, and every array (boundary_id, region, inverse_mean_ratio, inverted) must be the same
    in both readers; region must equal the input's;
  * computes vtkMeshQuality on OUT.vtu and compares with ventrack's q per cell:
      triangles: AspectFrobenius = q, Condition = q;
      tetrahedra: AspectFrobenius = q, Shape = 1/q, MeanRatio = q^(-3/2);
    relative difference <= 1e-9 for q < 1e3, and 1e-9 * (q / 1e3)^1.5 above;
  * writes a legacy ASCII .vtk with ventrack and reads it with VTK's legacy reader (fixed scalar);
  * writes boundary surfaces as .vtp, .obj and legacy POLYDATA .vtk and reads them with VTK:
    facet counts, points, closedness;
  * meshes a sphere written by VTK's legacy writers (ASCII and binary, versions 4.2 and 5.1,
    poly data and unstructured grid) with `ventrack mesh`: the same tetrahedra as from the same
    sphere as OBJ; two overlapping spheres in one legacy file are refused (exit 2);
  * writes a .pvd series with `ventrack series` and reads it with pyvista: the time values and
    each step's TimeValue field must match.
The ventrack binary is the first argument, or $VENTRACK_BIN, or target/release/ventrack.
Exits non-zero on any failure; prints a summary table.
"""
import os
import subprocess
import sys
import tempfile

import meshio
import numpy as np
import pyvista as pv
import vtk
from scipy.spatial import Delaunay
from vtk.util.numpy_support import vtk_to_numpy

RNG = np.random.default_rng(20261212)
FAILURES = []


def fail(msg):
    FAILURES.append(msg)
    print("FAIL:", msg)


def orient(points, cells):
    """Make every cell positively oriented (swap the last two vertices of negative ones)."""
    x = points[cells]
    if cells.shape[1] == 3:
        e1, e2 = x[:, 1, :2] - x[:, 0, :2], x[:, 2, :2] - x[:, 0, :2]
        det = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    else:
        det = np.linalg.det(np.stack([x[:, 1] - x[:, 0], x[:, 2] - x[:, 0], x[:, 3] - x[:, 0]], axis=1))
    cells = cells.copy()
    neg = det < 0
    cells[neg, -2], cells[neg, -1] = cells[neg, -1].copy(), cells[neg, -2].copy()
    return cells, np.abs(det)


def valid(points, cells, det):
    """ventrack's validity rule with a safety margin: |det| > 1e-12 h_max^D."""
    x = points[cells]
    d = cells.shape[1] - 1
    h2 = np.zeros(len(cells))
    for i in range(d + 1):
        for j in range(i + 1, d + 1):
            h2 = np.maximum(h2, ((x[:, i] - x[:, j]) ** 2).sum(axis=1))
    return det > 1e-12 * h2 ** (d / 2)


def disjoint(cells_pts):
    """Separate simplices (n, D+1, 3) as one mesh with its own points."""
    n, k, _ = cells_pts.shape
    return cells_pts.reshape(-1, 3), np.arange(n * k).reshape(n, k)


def cases():
    """(name, points (n,3), cells (m, D+1)) of valid meshes."""
    out = []
    # Random 2D Delaunay triangulation.
    p2 = RNG.random((40000, 2))
    t = Delaunay(p2).simplices
    p = np.c_[p2, np.zeros(len(p2))]
    out.append(("delaunay2d", p, t))
    # Random 3D Delaunay tetrahedralization (many slivers near the hull).
    p3 = RNG.random((6000, 3))
    out.append(("delaunay3d", p3, Delaunay(p3).simplices))
    n = 6000
    # Random triangles at random scales.
    s = 10.0 ** RNG.uniform(-3, 3, (n, 1, 1))
    tri = RNG.random((n, 3, 3)) * s
    tri[:, :, 2] = 0.0
    out.append(("random_triangles", *disjoint(tri)))
    # Near-degenerate triangles: the apex at height eps over a unit base.
    eps = 10.0 ** RNG.uniform(-8, -1, n)
    tri = np.zeros((n, 3, 3))
    tri[:, 1, 0] = 1.0
    tri[:, 2, 0] = RNG.uniform(-0.5, 1.5, n)
    tri[:, 2, 1] = eps
    out.append(("flat_triangles", *disjoint(tri)))
    # Random tetrahedra at random scales.
    s = 10.0 ** RNG.uniform(-3, 3, (n, 1, 1))
    out.append(("random_tets", *disjoint(RNG.random((n, 4, 3)) * s)))
    # Slivers: four points near the corners of a unit square, lifted by eps.
    eps = 10.0 ** RNG.uniform(-7, -1, n)
    tet = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)[None].repeat(n, 0)
    tet[:, :, :2] += RNG.uniform(-0.05, 0.05, (n, 4, 2))
    tet[:, 1, 2] = eps
    tet[:, 3, 2] = eps
    out.append(("slivers", *disjoint(tet)))
    # Caps and needles: the apex close to the base plane or far above it.
    base = np.array([[0, 0, 0], [1, 0, 0], [0.5, 0.8, 0], [0.5, 0.3, 0]], float)
    tet = base[None].repeat(n, 0)
    h = 10.0 ** RNG.uniform(-7, 3, n)
    tet[:, 3, 2] = h
    out.append(("caps_needles", *disjoint(tet)))
    res = []
    for name, p, c in out:
        c, det = orient(p, c)
        keep = valid(p, c, det)
        res.append((name, np.ascontiguousarray(p, float), np.ascontiguousarray(c[keep], np.int64)))
    return res


def to_vtk(points, cells, region):
    ctype = pv.CellType.TRIANGLE if cells.shape[1] == 3 else pv.CellType.TETRA
    g = pv.UnstructuredGrid({ctype: cells}, points)
    g.cell_data["region"] = region.astype(np.int32)
    return g


def write_input(path, mode, points, cells, region):
    if mode == "meshio":
        kind = "triangle" if cells.shape[1] == 3 else "tetra"
        meshio.Mesh(points, [(kind, cells)], cell_data={"region": [region.astype(np.int32)]}).write(path)
        return
    w = vtk.vtkXMLUnstructuredGridWriter()
    w.SetFileName(path)
    w.SetInputData(to_vtk(points, cells, region))
    if mode == "appended_raw":
        w.SetDataModeToAppended()
        w.EncodeAppendedDataOff()
        w.SetCompressorTypeToNone()
    elif mode == "appended_base64_zlib":
        w.SetDataModeToAppended()
        w.EncodeAppendedDataOn()
        w.SetCompressorTypeToZLib()
    elif mode == "inline_zlib_bigendian_uint64":
        w.SetDataModeToBinary()
        w.SetCompressorTypeToZLib()
        w.SetByteOrderToBigEndian()
        w.SetHeaderTypeToUInt64()
    elif mode == "inline_binary":
        w.SetDataModeToBinary()
        w.SetCompressorTypeToNone()
        w.SetHeaderTypeToUInt32()
    else:
        raise ValueError(mode)
    if not w.Write():
        raise RuntimeError(f"VTK could not write {path}")


def run(binary, *args):
    r = subprocess.run([binary, *map(str, args)], capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"ventrack {' '.join(map(str, args))} failed ({r.returncode}): {r.stderr}")
    return r.stdout


def read_vtk_xml(path):
    r = vtk.vtkXMLUnstructuredGridReader()
    r.SetFileName(path)
    r.Update()
    g = r.GetOutput()
    if g.GetNumberOfCells() == 0:
        raise RuntimeError(f"VTK read no cells from {path}")
    return g


def arrays(data):
    return {data.GetArrayName(i): vtk_to_numpy(data.GetArray(i)) for i in range(data.GetNumberOfArrays())}


def vtk_quality(g, measure):
    mq = vtk.vtkMeshQuality()
    mq.SetInputData(g)
    getattr(mq, f"SetTriangleQualityMeasureTo{measure}")() if measure in ("AspectFrobenius", "Condition") else None
    getattr(mq, f"SetTetQualityMeasureTo{measure}")() if measure in ("AspectFrobenius", "Shape", "MeanRatio") else None
    mq.Update()
    return vtk_to_numpy(mq.GetOutput().GetCellData().GetArray("Quality")).astype(float)


def check_quality(name, g, q, dim, stats):
    measures = (
        [("AspectFrobenius", lambda q: q), ("Condition", lambda q: q)]
        if dim == 2
        else [("AspectFrobenius", lambda q: q), ("Shape", lambda q: 1 / q), ("MeanRatio", lambda q: q ** -1.5)]
    )
    bound = 1e-9 * np.maximum(1.0, (q / 1e3) ** 1.5)
    for m, f in measures:
        v = vtk_quality(g, m)
        expect = f(q)
        rel = np.abs(v - expect) / np.abs(expect)
        worst = int(np.argmax(rel / bound))
        low = q < 1e3
        stats.append((name, m, len(q), float(rel.max()), float(rel[low].max()) if low.any() else 0.0, float(q.max())))
        if not np.all(rel <= bound):
            bad = int(np.sum(rel > bound))
            fail(f"{name} {m}: {bad} cells over the bound; worst cell {worst}: q={q[worst]:.6g} "
                 f"vtk={v[worst]:.17g} expected={expect[worst]:.17g} rel={rel[worst]:.3g}")


def write_legacy(path, data, binary, version):
    """Writes poly data or an unstructured grid with VTK's legacy writer."""
    w = vtk.vtkPolyDataWriter() if data.IsA("vtkPolyData") else vtk.vtkUnstructuredGridWriter()
    w.SetFileName(path)
    w.SetInputData(data)
    if binary:
        w.SetFileTypeToBinary()
    else:
        w.SetFileTypeToASCII()
    w.SetFileVersion(version)
    if w.Write() != 1:
        raise RuntimeError(f"VTK could not write {path}")


def write_obj(path, data):
    """The triangles of poly data or an unstructured grid as OBJ, coordinates exactly."""
    pts = vtk_to_numpy(data.GetPoints().GetData()).astype(np.float64)
    cells = data.GetPolys() if data.IsA("vtkPolyData") else data.GetCells()
    tris = vtk_to_numpy(cells.GetConnectivityArray()).reshape(-1, 3)
    with open(path, "w") as f:
        f.writelines(f"v {x!r} {y!r} {z!r}\n" for x, y, z in pts.tolist())
        f.writelines(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in tris.tolist())


def read_legacy(path, poly):
    r = vtk.vtkPolyDataReader() if poly else vtk.vtkUnstructuredGridReader()
    r.SetFileName(path)
    r.Update()
    return r.GetOutput()


def mesh_cells(binary, surface, out):
    """`ventrack mesh --boundary SURFACE --size 0.2`: the output's points and cells."""
    run(binary, "mesh", "--boundary", surface, "--size", 0.2, "--out", out, "-q")
    g = read_vtk_xml(out)
    return (vtk_to_numpy(g.GetPoints().GetData()),
            vtk_to_numpy(g.GetCells().GetConnectivityArray()))


def check_legacy_surfaces(binary, d):
    """A triangulated sphere from vtkSphereSource written by vtkPolyDataWriter (ASCII and
    binary, file versions 4.2 and 5.1, with the normals VTK adds) and by
    vtkUnstructuredGridWriter must mesh to exactly the tetrahedra of the same sphere as OBJ
    (with the coordinates that VTK's legacy reader reads back: ASCII files keep 6 digits);
    two overlapping spheres in one legacy file must be refused (exit 2, naming the file)."""
    src = vtk.vtkSphereSource()
    src.SetRadius(1.0)
    src.SetThetaResolution(32)
    src.SetPhiResolution(16)
    src.Update()
    sphere = src.GetOutput()
    grid = vtk.vtkAppendFilter()
    grid.SetInputData(sphere)
    grid.Update()
    for data, kind in [(sphere, "polydata"), (grid.GetOutput(), "grid")]:
        for file_type in ["ascii", "binary"]:
            for version in [42, 51]:
                name = f"sphere_{kind}_{file_type}_{version}"
                path = os.path.join(d, name + ".vtk")
                write_legacy(path, data, file_type == "binary", version)
                obj = os.path.join(d, name + ".obj")
                write_obj(obj, read_legacy(path, kind == "polydata"))
                ref = mesh_cells(binary, obj, os.path.join(d, name + "_obj.vtu"))
                got = mesh_cells(binary, path, os.path.join(d, name + "_vtk.vtu"))
                if not (len(ref[1]) > 1000 and all(np.array_equal(a, b) for a, b in zip(got, ref))):
                    fail(f"{name}.vtk: `ventrack mesh` gives other tetrahedra than from the same OBJ")
    shifted = vtk.vtkTransformPolyDataFilter()
    t = vtk.vtkTransform()
    t.Translate(0.7, 0.1, 0.0)
    shifted.SetTransform(t)
    shifted.SetInputData(sphere)
    both = vtk.vtkAppendPolyData()
    both.AddInputData(sphere)
    both.AddInputConnection(shifted.GetOutputPort())
    both.Update()
    bad = os.path.join(d, "two_spheres.vtk")
    write_legacy(bad, both.GetOutput(), True, 51)
    r = subprocess.run([binary, "mesh", "--boundary", bad, "--out", os.path.join(d, "bad.vtu")],
                       capture_output=True, text=True)
    if r.returncode != 2 or "two_spheres.vtk" not in r.stderr or "intersects itself" not in r.stderr:
        fail(f"two overlapping spheres: exit {r.returncode}, {r.stderr.strip()}")


def main():
    binary = sys.argv[1] if len(sys.argv) > 1 else os.environ.get("VENTRACK_BIN", "target/release/ventrack")
    if not os.path.exists(binary):
        print(f"ventrack binary not found: {binary} (build with cargo build --release)")
        return 2
    assert vtk.vtkVersion.GetVTKMajorVersion() == 9 and vtk.vtkVersion.GetVTKMinorVersion() >= 7, \
        f"VTK 9.7 needed, found {vtk.vtkVersion.GetVTKVersion()}"
    modes = ["appended_raw", "appended_base64_zlib", "inline_binary", "meshio", "inline_zlib_bigendian_uint64"]
    stats = []
    total = 0
    with tempfile.TemporaryDirectory() as d:
        for k, (name, p, c) in enumerate(cases()):
            dim = c.shape[1] - 1
            region = RNG.integers(0, 3, len(c)) if name.startswith("delaunay") else np.zeros(len(c), int)
            mode = modes[k % len(modes)]
            src = os.path.join(d, f"{name}_in.vtu")
            out = os.path.join(d, f"{name}.vtu")
            write_input(src, mode, p, c, region)
            extra = ["--compress"] if k % 2 else []
            run(binary, "convert", src, out, "--quality", *extra)
            g = read_vtk_xml(out)
            pts = vtk_to_numpy(g.GetPoints().GetData())
            conn = vtk_to_numpy(g.GetCells().GetConnectivityArray()).reshape(len(c), dim + 1)
            if not (np.array_equal(pts, p) and np.array_equal(conn, c)):
                fail(f"{name}: VTK reads different points or cells than the input")
            m = meshio.read(out)
            if not (np.array_equal(m.points, p) and np.array_equal(m.cells[0].data, c)):
                fail(f"{name}: meshio reads different points or cells than the input")
            va = {**arrays(g.GetPointData()), **arrays(g.GetCellData())}
            ma = {n: np.asarray(v).reshape(len(v), -1).squeeze(1) if np.ndim(v) == 2 and np.shape(v)[1] == 1 else v
                  for n, v in {**m.point_data, **{n: v[0] for n, v in m.cell_data.items()}}.items()}
            for a in ["boundary_id", "region", "inverse_mean_ratio", "inverted"]:
                if a not in va or a not in ma or not np.array_equal(va[a], ma[a]):
                    fail(f"{name}: array '{a}' differs between VTK and meshio (or is missing)")
            if not np.array_equal(va.get("region"), region):
                fail(f"{name}: region differs from the input")
            if va["inverted"].any():
                fail(f"{name}: ventrack reports inverted cells in a valid mesh")
            check_quality(f"{name} ({mode}{', zlib out' if extra else ''})", g, va["inverse_mean_ratio"], dim, stats)
            total += len(c)
        # Legacy ASCII VTK read by VTK's legacy reader: points, cells and the fixed scalar.
        legacy = os.path.join(d, "delaunay2d.vtk")
        run(binary, "convert", os.path.join(d, "delaunay2d.vtu"), legacy)
        r = vtk.vtkUnstructuredGridReader()
        r.SetFileName(legacy)
        r.ReadAllScalarsOn()
        r.Update()
        lg = r.GetOutput()
        ref = read_vtk_xml(os.path.join(d, "delaunay2d.vtu"))
        fixed = vtk_to_numpy(lg.GetPointData().GetArray("fixed"))
        bid = vtk_to_numpy(ref.GetPointData().GetArray("boundary_id"))
        if not (np.array_equal(vtk_to_numpy(lg.GetPoints().GetData()), vtk_to_numpy(ref.GetPoints().GetData()))
                and np.array_equal(fixed, (bid > 0).astype(fixed.dtype))):
            fail("legacy .vtk: VTK's legacy reader reads different points or fixed flags")
        # Boundary surfaces (VTP, OBJ) read by VTK: facet counts, points, closedness.
        for name, per_cell, kind in [("slivers", 4, "polys"), ("flat_triangles", 3, "lines")]:
            src = os.path.join(d, f"{name}.vtu")
            n = read_vtk_xml(src).GetNumberOfCells()
            pts_in = np.unique(vtk_to_numpy(read_vtk_xml(src).GetPoints().GetData()), axis=0)
            for ext in ["vtp", "obj", "vtk"]:
                out = os.path.join(d, f"{name}_boundary.{ext}")
                if ext == "vtk":
                    # Surface to legacy POLYDATA: through the .vtp, since a mesh to .vtk stays a mesh.
                    run(binary, "convert", os.path.join(d, f"{name}_boundary.vtp"), out)
                else:
                    run(binary, "convert", src, out)
                r = {"vtp": vtk.vtkXMLPolyDataReader, "obj": vtk.vtkOBJReader,
                     "vtk": vtk.vtkPolyDataReader}[ext]()
                r.SetFileName(out)
                r.Update()
                s_ = r.GetOutput()
                got = s_.GetNumberOfPolys() if kind == "polys" else s_.GetNumberOfLines()
                pts = np.unique(vtk_to_numpy(s_.GetPoints().GetData()), axis=0)
                if got != per_cell * n or not np.array_equal(pts, pts_in):
                    fail(f"{name} boundary .{ext}: VTK reads {got} {kind} (expected {per_cell * n}) "
                         f"or different points")
                if ext in ("vtp", "vtk") and kind == "polys":
                    fe = vtk.vtkFeatureEdges()
                    fe.SetInputData(s_)
                    fe.BoundaryEdgesOn()
                    fe.NonManifoldEdgesOn()
                    fe.FeatureEdgesOff()
                    fe.ManifoldEdgesOff()
                    fe.Update()
                    if fe.GetOutput().GetNumberOfCells() != 0:
                        fail(f"{name} boundary .vtp is not closed for VTK")
        # Closed surfaces written by VTK's legacy writers, meshed by `ventrack mesh`.
        check_legacy_surfaces(binary, d)
        # A .pvd series read by pyvista with the right times.
        times = [0.0, 2.5, 7.25]
        steps = []
        for i, t in enumerate(times):
            s = os.path.join(d, f"step_{i}.vtu")
            run(binary, "convert", os.path.join(d, "delaunay3d.vtu"), s, "--time", t)
            steps.append(s)
        pvd = os.path.join(d, "series.pvd")
        run(binary, "series", pvd, *steps, "--times", ",".join(map(str, times)))
        reader = pv.PVDReader(pvd)
        got = list(reader.time_values)
        if got != times:
            fail(f"pvd: pyvista reads times {got}, expected {times}")
        for i, t in enumerate(times):
            reader.set_active_time_value(t)
            block = reader.read()[0]
            tv = np.asarray(block.field_data["TimeValue"]).ravel()
            if block.n_cells != read_vtk_xml(steps[i]).GetNumberOfCells() or list(tv) != [t]:
                fail(f"pvd step {i}: TimeValue {list(tv)} or cell count wrong")
    print(f"{'case':<52} {'measure':<16} {'cells':>7} {'max rel diff':>12} {'(q < 1e3)':>10} {'max q':>9}")
    for name, m, n, rel, rel_low, qmax in stats:
        print(f"{name:<52} {m:<16} {n:>7} {rel:>12.3e} {rel_low:>10.3e} {qmax:>9.3g}")
    worst = max(s[3] for s in stats)
    worst_low = max(s[4] for s in stats)
    print(f"cells cross-checked: {total}; largest relative difference: {worst:.3e} "
          f"({worst_low:.3e} over cells with q < 1e3)")
    if total < 100_000:
        fail(f"only {total} cells checked (at least 100k required)")
    if FAILURES:
        print(f"{len(FAILURES)} failure(s)")
        return 1
    print("all cross-checks passed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
