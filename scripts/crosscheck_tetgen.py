"""Cross-check ventrack's 3D isosurface stuffing against TetGen on the same closed surfaces.

For each domain -- a sphere, an ellipsoid with an ellipsoidal cavity, the ventricles of the
shipped MNI crop -- a closed surface is built by marching cubes (of the analytic level set at the
lattice spacing, or of the ventricle mask that `ventrack segment` writes, lightly smoothed),
written as OBJ, and meshed
  * by the ventrack binary: `$VENTRACK mesh --boundary S.obj --size H --out M.vtu` (the
    surface is turned into a grid signed distance, then stuffed), and
  * by TetGen (pip package `tetgen`, `-pq1.414` plus a volume bound of 2.6 times ventrack's mean
    cell volume, which gives about as many cells) on the same surface.
Both meshes are measured by the same code here (dihedral angles, inverse mean ratio of eq. (7))
and printed side by side with counts and times.

Checks (exit 1 on failure), the issue's criteria: on every domain ventrack's minimum dihedral
angle is at least 10 degrees and its average inverse mean ratio at most 10% above TetGen's.

Environment: VENTRACK, the path of the ventrack binary (default target/release/ventrack).
Usage: python scripts/crosscheck_tetgen.py [--full]
(default: about 10^4-10^5 cells per domain; --full: finer lattices, minutes of TetGen)
"""

import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import meshio
import numpy as np
import tetgen
from scipy.ndimage import gaussian_filter
from skimage.measure import marching_cubes

ROOT = Path(__file__).resolve().parent.parent
VENTRACK = os.environ.get("VENTRACK", str(ROOT / "target" / "release" / "ventrack"))


def analytic(domain):
    """The level set of an analytic domain (negative inside), its box and TetGen hole points."""
    if domain == "sphere":
        return (lambda x, y, z: np.sqrt(x * x + y * y + z * z) - 1.0), (-1.0, 1.0), []
    if domain == "ellipsoid_cavity":
        def f(x, y, z):
            outer = (np.sqrt((x / 1.6) ** 2 + (y / 1.1) ** 2 + (z / 0.9) ** 2) - 1.0) * 0.9
            cav = (np.sqrt(((x - 0.2) / 0.6) ** 2 + (y / 0.35) ** 2 + (z / 0.3) ** 2) - 1.0) * 0.3
            return np.maximum(outer, -cav)
        return f, (-1.6, 1.6), [(0.2, 0.0, 0.0)]
    raise ValueError(domain)


def read_nifti_f32(path):
    """A float32 NIfTI-1 volume (as `ventrack segment --out X.nii` writes) as an (x, y, z) array
    and its voxel size."""
    b = Path(path).read_bytes()
    dim = np.frombuffer(b, "<i2", 8, 40)
    dtype, pixdim = np.frombuffer(b, "<i2", 1, 70)[0], np.frombuffer(b, "<f4", 8, 76)
    off = int(np.frombuffer(b, "<f4", 1, 108)[0])
    if dtype != 16:
        raise ValueError(f"{path}: NIfTI datatype {dtype}, expected float32 (16)")
    nx, ny, nz = (int(d) for d in dim[1:4])
    data = np.frombuffer(b, "<f4", nx * ny * nz, off).reshape(nz, ny, nx).transpose(2, 1, 0)
    return data, tuple(float(s) for s in pixdim[1:4])


def surface(domain, h, work):
    """A closed surface (vertices, triangles) of the domain and TetGen's hole points."""
    if domain == "mni_ventricles":
        mask = work / "mni_mask.nii"
        crop = ROOT / "data" / "mni_ventricles_crop.nii.gz"
        subprocess.run([VENTRACK, "segment", str(crop), "--filter", "3", "--threshold", "90",
                        "--out", str(mask), "--quiet"], check=True)
        m, sp = read_nifti_f32(mask)
        m = gaussian_filter(np.pad(m, 2).astype(float), 0.7)
        verts, faces, _, _ = marching_cubes(m, level=0.5, spacing=sp)
        return verts, faces.astype(np.int32), []
    f, (lo, hi), holes = analytic(domain)
    ax = np.arange(lo - 2 * h, hi + 2 * h + h / 2, h)
    x, y, z = np.meshgrid(ax, ax, ax, indexing="ij")
    verts, faces, _, _ = marching_cubes(f(x, y, z), level=0.0, spacing=(h, h, h))
    return verts + ax[0], faces.astype(np.int32), holes


def write_obj(path, verts, faces):
    with open(path, "w") as fh:
        fh.writelines(f"v {x:.9g} {y:.9g} {z:.9g}\n" for x, y, z in verts)
        fh.writelines(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in faces)


def tet_quality(p, t):
    """Dihedral angles min/max (degrees), inverse mean ratio min/avg/max, total volume."""
    x = p[t]  # (n, 4, 3)
    a = np.stack([x[:, 1] - x[:, 0], x[:, 2] - x[:, 0], x[:, 3] - x[:, 0]], axis=2)
    s3, s2 = np.sqrt(3.0), np.sqrt(2.0)
    winv = np.array([[1.0, -1.0 / s3, -1.0 / (s2 * s3)],
                     [0.0, 2.0 / s3, -1.0 / (s2 * s3)],
                     [0.0, 0.0, s3 / s2]])
    m = a @ winv
    det = np.abs(np.linalg.det(m))
    q = (m ** 2).sum(axis=(1, 2)) / (3.0 * det ** (2.0 / 3.0))
    # Dihedral angles from the gradients of the barycentric coordinates.
    inv = np.linalg.inv(a)  # rows: gradients of barycentrics 1..3
    g = np.concatenate([-inv.sum(axis=1, keepdims=True), inv], axis=1)  # (n, 4, 3)
    gn = g / np.linalg.norm(g, axis=2, keepdims=True)
    angs = []
    for i in range(4):
        for j in range(i + 1, 4):
            c = -(gn[:, i] * gn[:, j]).sum(axis=1)
            angs.append(np.degrees(np.arccos(np.clip(c, -1.0, 1.0))))
    angs = np.stack(angs, axis=1)
    vol = np.abs(np.linalg.det(a)).sum() / 6.0
    return angs.min(), angs.max(), q.min(), q.mean(), q.max(), vol


def row(domain, tool, cells, points, t, qual):
    dmin, dmax, qmin, qavg, qmax, _ = qual
    return (f"{domain:<17} {tool:<9} {cells:>9} {points:>8} {t:>7.3f} {dmin:>7.2f} "
            f"{dmax:>7.2f} {qmin:>6.3f} {qavg:>6.3f} {qmax:>6.3f}")


def main():
    full = "--full" in sys.argv
    if not Path(VENTRACK).is_file():
        print(f"no ventrack binary at {VENTRACK} (set VENTRACK or build with cargo build "
              "--release)", file=sys.stderr)
        return 1
    runs = ([("sphere", 0.037), ("ellipsoid_cavity", 0.05), ("mni_ventricles", 1.0)] if full
            else [("sphere", 0.08), ("ellipsoid_cavity", 0.08), ("mni_ventricles", 2.0)])
    print(f"{'domain':<17} {'tool':<9} {'cells':>9} {'points':>8} {'time_s':>7} "
          f"{'dih_min':>7} {'dih_max':>7} {'q_min':>6} {'q_avg':>6} {'q_max':>6}")
    failures = []
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        for domain, h in runs:
            verts, faces, holes = surface(domain, h, work)
            obj, vtu = work / f"{domain}.obj", work / f"{domain}.vtu"
            write_obj(obj, verts, faces)
            t0 = time.perf_counter()
            r = subprocess.run([VENTRACK, "mesh", "--boundary", str(obj), "--size", str(h),
                                "--grade", "0", "--out", str(vtu)],
                               capture_output=True, text=True)
            wall = time.perf_counter() - t0
            if r.returncode != 0:
                failures.append(f"{domain}: ventrack exit {r.returncode}: {r.stderr.strip()}")
                continue
            # The binary reports the stuffing time; the wall time adds I/O and the sampling.
            ms = re.search(r"([0-9.]+) s;", r.stdout)
            t_stuff = float(ms.group(1)) if ms else float("nan")
            mesh = meshio.read(vtu)
            tets = mesh.cells_dict["tetra"]
            qv = tet_quality(mesh.points, tets)
            amax = qv[5] / len(tets) * 2.6
            tg = tetgen.TetGen(verts, faces)
            for hp in holes:
                tg.add_hole(hp)
            t0 = time.perf_counter()
            nodes, elems, _, _ = tg.tetrahedralize(switches=f"pq1.414a{amax:.8g}Q")
            tt = time.perf_counter() - t0
            elems = np.asarray(elems)[:, :4]
            qt = tet_quality(np.asarray(nodes), elems)
            print(row(domain, "ventrack", len(tets), len(mesh.points), wall, qv))
            print(row(f"  h={h}", "tetgen", len(elems), len(nodes), tt, qt))
            print(f"{'':<17} {'ratio':<9} {len(tets) / len(elems):>9.2f} {'':>8} "
                  f"{wall / tt:>7.3f}   (ventrack / tetgen, wall time; ventrack's stuffing "
                  f"alone {t_stuff:.3f} s; volumes {qv[5]:.5g} / {qt[5]:.5g})")
            checks = [("ventrack", qv)]
            if domain != "mni_ventricles":
                # The graded lattice (--grade 1): the same surface lattice, coarser inside.
                gvtu = work / f"{domain}_graded.vtu"
                t0 = time.perf_counter()
                r = subprocess.run([VENTRACK, "mesh", "--boundary", str(obj), "--size", str(h),
                                    "--grade", "1", "--out", str(gvtu)],
                                   capture_output=True, text=True)
                gwall = time.perf_counter() - t0
                if r.returncode != 0:
                    failures.append(f"{domain}: ventrack --grade 1 exit {r.returncode}: "
                                    f"{r.stderr.strip()}")
                else:
                    gm = meshio.read(gvtu)
                    gt = gm.cells_dict["tetra"]
                    qg = tet_quality(gm.points, gt)
                    print(row("  --grade 1", "ventrack", len(gt), len(gm.points), gwall, qg))
                    print(f"{'':<17} {'ratio':<9} {len(gt) / len(elems):>9.2f} {'':>8} "
                          f"{gwall / tt:>7.3f}   (graded ventrack / tetgen; volume "
                          f"{qg[5]:.5g})")
                    checks.append(("ventrack --grade 1", qg))
            for name, q in checks:
                if q[0] < 10.0:
                    failures.append(f"{domain}: {name} min dihedral {q[0]:.2f} < 10")
                if q[3] > 1.10 * qt[3]:
                    failures.append(f"{domain}: {name} avg inverse mean ratio {q[3]:.4f} "
                                    f"> 1.1 x tetgen {qt[3]:.4f}")
    if failures:
        print("FAILED:\n  " + "\n  ".join(failures))
        return 1
    print(f"ok: {len(runs)} domains, ventrack min dihedral >= 10 deg and avg inverse mean ratio "
          "within 10% of TetGen's")
    return 0


if __name__ == "__main__":
    sys.exit(main())
