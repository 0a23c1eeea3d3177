#!/usr/bin/env python3
"""Cross-check every output of a 2D and a 3D `ventrack run` with VTK, meshio and nibabel, as
the users of ParaView, Python, ITK-SNAP, FSLeyes and 3D Slicer read them:

  * every `.pvd` lists files that exist; `times.pvd` and `boundary.pvd` hold the scan times,
    and each listed file's `TimeValue` equals its time; `times.pvd` lists step files (no copies);
  * every `.vtu` is read by VTK and by meshio (zlib-compressed): `inverted`, `region` and
    `boundary_id` are Int32, `displacement` and `inverse_mean_ratio` Float64;
  * every `boundary_T.vtp` carries `movement`, `normal_displacement` and
    `normal_displacement_since_first` (0 at the first time);
  * `volumes.csv`: each ventricle's area / volume recomputed here from the boundary's points
    (the holes of the tracked boundary) equals the file's, and the total is within 8% of the
    truth's; `quality.json` holds the version, command line, settings and input checksums;
  * the NIfTI copies of the masks and level sets have the scans' geometry in RAS+: a PNG scan
    (2D, a one-slice volume with the slice's in-plane geometry), a NIfTI scan (the input's own
    affine) and a DICOM series made here from that NIfTI (LPS in the files, so its copies must
    come back to the NIfTI's RAS+ affine);
  * no DICOM patient tag (name, ID, birth date) appears in any output file.

The ventrack binary: $VENTRACK, else target/release/ventrack. Exits non-zero on any failure.
"""
import csv
import json
import os
import struct
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

import meshio
import nibabel as nib
import numpy as np
import vtk
from vtk.util.numpy_support import vtk_to_numpy

ROOT = Path(__file__).resolve().parent.parent
VENTRACK = os.environ.get("VENTRACK", str(ROOT / "target" / "release" / "ventrack"))
FAILURES = []
PATIENT = [b"DOE^JANE", b"PID-7734291", b"19450317"]


def fail(msg):
    FAILURES.append(msg)
    print("FAIL:", msg)


def check(ok, msg):
    if not ok:
        fail(msg)


def pvd(path):
    root = ET.parse(path).getroot()
    return [(float(d.get("timestep")), path.parent / d.get("file")) for d in root.iter("DataSet")]


def read_vtk(path):
    r = vtk.vtkXMLUnstructuredGridReader() if path.suffix == ".vtu" else vtk.vtkXMLPolyDataReader()
    r.SetFileName(str(path))
    r.Update()
    return r.GetOutput()


def time_value(data):
    a = data.GetFieldData().GetArray("TimeValue")
    return None if a is None else a.GetValue(0)


def array_type(data, kind, name):
    arrays = data.GetPointData() if kind == "point" else data.GetCellData()
    a = arrays.GetArray(name)
    return None if a is None else a.GetDataTypeAsString()


def check_meshes(out):
    times = pvd(out / "times.pvd")
    series = pvd(out / "series.pvd")
    check([f for _, f in times if f not in [g for _, g in series]] == [], f"{out}: times.pvd lists copies")
    check(not list(out.glob("time_*.vtu")), f"{out}: time_*.vtu copies written")
    first = None
    for name in ["series.pvd", "deformed.pvd"]:
        for t, f in pvd(out / name):
            check(f.exists(), f"{f} missing")
            check(b"vtkZLibDataCompressor" in f.read_bytes()[:400], f"{f}: not zlib-compressed")
            g = read_vtk(f)
            check(abs(time_value(g) - t) < 1e-12, f"{f}: TimeValue {time_value(g)} != {t}")
            for kind, a, ty in [("cell", "inverted", "int"), ("cell", "region", "int"),
                                ("point", "boundary_id", "int"), ("point", "displacement", "double"),
                                ("cell", "inverse_mean_ratio", "double")]:
                check(array_type(g, kind, a) == ty, f"{f}: {a} is {array_type(g, kind, a)}, not {ty}")
            m = meshio.read(f)
            check(m.cell_data["inverted"][0].dtype == np.int32, f"{f}: meshio reads inverted as {m.cell_data['inverted'][0].dtype}")
            check(np.all(m.cell_data["inverted"][0] == 0), f"{f}: an inverted cell")
            if first is None:
                first = m.points
            d = m.point_data["displacement"]
            check(np.abs(m.points - first - d).max() < 1e-9, f"{f}: displacement != points - initial points")
    return [t for t, _ in times]


def hole_measures(points, facets, dim):
    """The area / volume of every hole (negative component) of an outward-oriented boundary."""
    n = len(points)
    parent = list(range(n))

    def find(a):
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    for f in facets:
        for a, b in zip(f[:-1], f[1:]):
            parent[find(a)] = find(b)
    labels, measures = {}, []
    for f in facets:
        r = find(f[0])
        if r not in labels:
            labels[r] = len(measures)
            measures.append(0.0)
        p = points[f]
        if dim == 2:
            m = 0.5 * (p[0, 0] * p[1, 1] - p[1, 0] * p[0, 1])
        else:
            m = np.dot(p[0], np.cross(p[1], p[2])) / 6.0
        measures[labels[r]] += m
    return [-m for m in measures if m < 0]


def check_boundaries(out, scan_times, dim):
    b = pvd(out / "boundary.pvd")
    check([t for t, _ in b] == scan_times, f"{out}: boundary.pvd times {[t for t, _ in b]} != {scan_times}")
    rows = list(csv.DictReader(open(out / "volumes.csv")))
    rec = json.load(open(out / "quality.json"))
    unit = "mm2" if dim == 2 else "mm3"
    for k, (t, f) in enumerate(b):
        g = read_vtk(f)
        check(abs(time_value(g) - t) < 1e-12, f"{f}: TimeValue")
        for a in ["movement", "normal_displacement", "normal_displacement_since_first"]:
            check(array_type(g, "point", a) == "double", f"{f}: no {a}")
        sn = vtk_to_numpy(g.GetPointData().GetArray("normal_displacement"))
        if k == 0:
            check(np.all(sn == 0), f"{f}: normal displacement at the first time")
        pts = vtk_to_numpy(g.GetPoints().GetData())[:, :dim]
        cells = g.GetLines() if dim == 2 else g.GetPolys()
        facets = vtk_to_numpy(cells.GetConnectivityArray()).reshape(-1, dim)
        ours = hole_measures(pts, facets, dim)
        row = rows[k]
        theirs = [float(row[c]) for c in row if c.startswith("ventricle_") and row[c]]
        check(np.allclose(ours, theirs, rtol=1e-9), f"{f}: ventricles {ours} != volumes.csv {theirs}")
        truth = float(row[f"truth_{unit}"])
        check(abs(sum(ours) - truth) < 0.08 * truth, f"{f}: tracked {sum(ours):.1f} vs truth {truth:.1f}")
        print(f"  t = {t}: tracked {sum(ours):.1f} {unit}, truth {truth:.1f} ({100 * (sum(ours) - truth) / truth:+.1f}%)")
    p = rec.get("provenance") or {}
    check(p.get("version", "").startswith("ventrack "), f"{out}: no version")
    check(len(p.get("command_line", [])) >= 2, f"{out}: no command line")
    check(isinstance(p.get("settings", {}).get("warp"), dict), f"{out}: no resolved settings")
    check(all(len(i["crc32"]) == 8 for i in p.get("inputs", [])) and p.get("inputs"), f"{out}: no checksums")


def vti_affine(path):
    """The voxel-to-world affine of a .vti scan (VTK 9 reads Direction)."""
    r = vtk.vtkXMLImageDataReader()
    r.SetFileName(str(path))
    r.Update()
    im = r.GetOutput()
    d = np.array([im.GetDirectionMatrix().GetElement(i, j) for i in range(3) for j in range(3)]).reshape(3, 3)
    a = np.eye(4)
    a[:3, :3] = d * np.array(im.GetSpacing())
    a[:3, 3] = im.GetOrigin()
    return a, im.GetDimensions()


def check_nifti(out, expected, label):
    """Every NIfTI copy: RAS+ affine `expected(t)` (4x4), the masks as uint8 labels."""
    for t, _ in enumerate(pvd(out / "scans.pvd")):
        for what in ["ventricles", "outer", "level_set", "domain_level_set"]:
            f = out / "scans" / f"{what}_{t:03}.nii.gz"
            img = nib.load(f)
            want, dims = expected(t)
            check(img.ndim == 3 and tuple(img.shape) == tuple(dims), f"{f}: shape {img.shape} != {dims}")
            check(np.abs(img.affine - want).max() < 1e-3, f"{label} {f}: affine\n{img.affine}\n!= \n{want}")
            check(int(img.header["sform_code"]) > 0, f"{f}: no sform")
            if what in ["ventricles", "outer"]:
                check(img.get_data_dtype() == np.uint8, f"{f}: mask stored as {img.get_data_dtype()}")
                v = np.asarray(img.dataobj)
                check(set(np.unique(v)) <= {0, 1}, f"{f}: mask values {np.unique(v)}")


def run(scenario, out):
    r = subprocess.run([VENTRACK, "run", str(scenario), "--out", str(out), "--quiet"], capture_output=True, text=True)
    if r.returncode != 0:
        fail(f"{scenario}: exit {r.returncode}: {r.stderr}")
        return False
    return True


def element(tag, vr, value):
    g, e = tag
    if isinstance(value, str):
        value = value.encode()
        if len(value) % 2:
            value += b"\0" if vr == "UI" else b" "
    if vr in ("OB", "OW", "UN", "SQ", "UT"):
        return struct.pack("<HH2sHI", g, e, vr.encode(), 0, len(value)) + value
    return struct.pack("<HH2sH", g, e, vr.encode(), len(value)) + value


def write_dicom_series(nifti, folder):
    """The NIfTI volume as a DICOM series (one uncompressed slice per file, LPS coordinates),
    with patient tags that must never reach an output."""
    img = nib.load(nifti)
    data = np.asarray(img.dataobj).astype(np.float64)
    a = img.affine.copy()
    a[:2, :] *= -1  # RAS+ to LPS
    nx, ny, nz = data.shape
    col_dir = a[:3, 0] / np.linalg.norm(a[:3, 0])
    row_dir = a[:3, 1] / np.linalg.norm(a[:3, 1])
    si, sj = np.linalg.norm(a[:3, 0]), np.linalg.norm(a[:3, 1])
    ds = lambda v: "\\".join(f"{x:.6f}" for x in v)
    series = "1.2.826.0.1.3680043.9.7734.1"
    folder.mkdir(parents=True, exist_ok=True)
    for k in range(nz):
        uid = f"{series}.{k + 1}"
        meta_body = (element((2, 1), "OB", b"\0\1") + element((2, 2), "UI", "1.2.840.10008.5.1.4.1.1.2")
                     + element((2, 3), "UI", uid) + element((2, 0x10), "UI", "1.2.840.10008.1.2.1"))
        meta = element((2, 0), "UL", struct.pack("<I", len(meta_body))) + meta_body
        pix = np.clip(np.round(data[:, :, k].T), 0, 65535).astype("<u2").tobytes()
        body = b"".join([
            element((8, 0x16), "UI", "1.2.840.10008.5.1.4.1.1.2"), element((8, 0x18), "UI", uid),
            element((0x10, 0x10), "PN", PATIENT[0].decode()), element((0x10, 0x20), "LO", PATIENT[1].decode()),
            element((0x10, 0x30), "DA", PATIENT[2].decode()),
            element((0x20, 0x0E), "UI", series),
            element((0x20, 0x32), "DS", ds(a[:3, :3] @ [0, 0, k] + a[:3, 3])),
            element((0x20, 0x37), "DS", ds(list(col_dir) + list(row_dir))),
            element((0x28, 2), "US", struct.pack("<H", 1)), element((0x28, 4), "CS", "MONOCHROME2"),
            element((0x28, 0x10), "US", struct.pack("<H", ny)), element((0x28, 0x11), "US", struct.pack("<H", nx)),
            element((0x28, 0x30), "DS", ds([sj, si])),
            element((0x28, 0x100), "US", struct.pack("<H", 16)), element((0x28, 0x101), "US", struct.pack("<H", 16)),
            element((0x28, 0x102), "US", struct.pack("<H", 15)), element((0x28, 0x103), "US", struct.pack("<H", 0)),
            element((0x7FE0, 0x10), "OW", pix),
        ])
        (folder / f"slice{k:04}.dcm").write_bytes(b"\0" * 128 + b"DICM" + meta + body)


def no_patient_tags(out):
    for f in out.rglob("*"):
        if f.is_file():
            b = f.read_bytes()
            if f.suffix == ".gz":
                import gzip
                b = gzip.decompress(b)
            for tag in PATIENT:
                check(tag not in b, f"{f}: holds the DICOM patient tag {tag!r}")


def main():
    scen = ROOT / "data" / "scenarios"
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for name, dim in [("phantom2d_sim3.toml", 2), ("synthetic3d_sim3.toml", 3)]:
            out = tmp / name.replace(".toml", "")
            print(f"{name}:")
            if not run(scen / name, out):
                continue
            times = check_meshes(out)
            check_boundaries(out, times, dim)
            if dim == 2:
                # PNG scans: the copies have the scan's own (in-plane) geometry.
                check_nifti(out, lambda t: vti_affine(out / "scans" / f"scan_{t:03}.vti"), "PNG")
            else:
                files = sorted((ROOT / "data" / "synthetic3d").glob("image_t*.nii.gz"))
                check_nifti(out, lambda t: (nib.load(files[t]).affine, nib.load(files[t]).shape), "NIfTI")
        # A DICOM series of the first two 3D scans: LPS in the files, RAS+ in the copies.
        print("DICOM series:")
        src = [ROOT / "data" / "synthetic3d" / f"image_t{t}.nii.gz" for t in (0, 1)]
        lines = ['name = "DICOM cross-check"', 'output = "out"']
        for t, f in enumerate(src):
            write_dicom_series(f, tmp / "dicom" / f"t{t}")
            lines += ["[[scans]]", f'file = "t{t}"', f"time = {t}", "threshold = 100", "keep = 2", "brain_threshold = 25"]
        scenario = tmp / "dicom" / "scenario.toml"
        scenario.write_text("\n".join(lines) + "\n")
        out = tmp / "dicom" / "out"
        if run(scenario, out):
            check_nifti(out, lambda t: (nib.load(src[t]).affine, nib.load(src[t]).shape), "DICOM")
            no_patient_tags(out)
            check(len(pvd(out / "boundary.pvd")) == 2, "DICOM run: boundary.pvd")
    if FAILURES:
        print(f"{len(FAILURES)} failures")
        sys.exit(1)
    print("all outputs cross-checked")


if __name__ == "__main__":
    main()
