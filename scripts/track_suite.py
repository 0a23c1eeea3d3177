"""Acceptance suite of the tracking (outside CI): phantoms nobody tuned to, the scenario a new
user would write, and the distance of every tracked boundary to the phantom's truth.

For each phantom (a base image and its base ventricle mask, made by scripts/extract_mni.py; a
deformation setting; a noise seed) it
  1. writes the series with `ventrack phantom` (partial-volume rims),
  2. writes the scenario a new user would write: 3x3 mean filter, the threshold halfway between
     the CSF and tissue levels (truth.csv), one seed per ventricle part of the base mask at
     every scan (the deepest voxel of the true ventricles nearest to that part; a true part
     that holds no such seed gets its own), brain threshold 30 (above the background) where
     the image has a background, every other setting default; no `keep`,
  3. runs `ventrack run` (recording the exit code and the message when it stops),
  4. measures every time the run wrote against the truth:
     - mean and Hausdorff distance (voxels) between the tracked ventricle boundary
       (boundary_TTT.vtp; the brain's boundary told apart by its distance to the true brain
       boundary) and the true boundary (the 1/2 contour of the true coverage, truth_tT.vti):
       mean = average of the two directed means over densely resampled boundaries,
       Hausdorff = the larger directed maximum;
     - area (2D, signed polygon area per loop) or volume (3D, closed surface per component)
       from the tracked boundary against the truth's (sum of the coverage);
     - every true part (face-connected part of coverage >= 1/2, of inscribed radius at least
       1.5 voxels; thinner fragments left by a shrink are counted apart, left out of the
       distances, and how far the tracked boundary is from them is printed) tracked: as many
       tracked ventricle components as true parts, and each true part's boundary within 2
       voxels of the tracked one;
     - worst inverse mean ratio (computed here from the points) of the mesh at that time, and
       inverted cells (signed measure against the mesh's majority sign) of every VTU written
       for the steps up to that time.
It prints one row per (phantom, time) with PASS/FAIL against the acceptance and a summary.

Sets: "shipped" (the shipped 2D and 3D series, regenerated with partial-volume rims),
"development" (slices z = +14, +18 mm and the 3D crop, settings dev-*) and "held-out" (slices
z = +10, +24 mm and the 3D crop, settings held-*), different slices and settings; "held-out-2"
(slices z = +6, +16, +26 mm, settings held2-*), added once the first sets had been looked at,
for a report on data nobody tuned to.

Run: .venv/bin/python scripts/track_suite.py [--ventrack PATH] [--out DIR] [--quick]
     [--seeds 1,2] [--set development|held-out|held-out-2|shipped] [--timeout S]
Needs numpy, scipy, scikit-image, vtk (scripts/requirements.txt).
"""

import argparse
import csv
import os
import subprocess
import sys
import tempfile
import time

import numpy as np
from scipy import ndimage as ndi
from scipy.spatial import cKDTree
from skimage import measure

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DATA = os.path.join(ROOT, "data")
TIMES = [0, 3, 6, 12]
ACCEPT = {"mean": 0.5, "hausdorff": 2.0, "area": 0.03, "imr2": 3.0, "imr3": 4.0}

# Deformation settings (ventrack phantom flags). {septum} and {collapse*} are filled from the
# base mask: the midpoint between the two anterior parts (frontal horns), the deepest voxel of
# the named part.
SETTINGS = {
    # shipped series, as the data README makes them (with partial-volume rims)
    "shipped-2d": "--times 4 --enlarge 2",
    "shipped-3d": "--times 4 --enlarge 3 --brain-growth 2",
    # development
    "dev-shrink": "--times 4 --enlarge 2 --shrink 1.5 --noise ct --sigma 5",
    "dev-septum-collapse": "--times 4 --enlarge 2.5 --shrink 1 --septum {septum} "
    "--collapse {collapse_posterior_right} --noise ct --sigma 5",
    "dev-3d": "--times 4 --enlarge 2 --shrink 0.5 --brain-growth 0 --noise ct --sigma 5",
    # held out
    "held-shrink-shunt": "--times 4 --enlarge 3 --shrink 2 --shunt {collapse_anterior_left} "
    "--noise mr --sigma 6",
    "held-collapse": "--times 4 --enlarge 1.5 --shrink 1.2 --collapse {collapse_anterior_left} "
    "--septum {septum} --noise mr --sigma 6",
    "held-3d": "--times 4 --enlarge 1.5 --shrink 1 --brain-growth 0 --collapse {collapse_left} "
    "--noise mr --sigma 6",
    # held out, second set: slices and settings added after the tracking work of the first
    # sets was done, run only to report
    "held2-shrink-septum": "--times 4 --enlarge 2.2 --shrink 1.8 --septum {septum} --noise ct "
    "--sigma 7",
    "held2-collapse": "--times 4 --enlarge 2 --shrink 1.3 --collapse {collapse_posterior_right} "
    "--noise mr --sigma 5",
    "held2-shrink": "--times 4 --enlarge 2.8 --shrink 2.2 --noise mr --sigma 4",
}

# (name, set, base image, base mask, setting); base paths relative to data/.
PHANTOMS = [
    ("shipped-2d-z18", "shipped", "mni_axial_ventricles.png", "keep2", "shipped-2d"),
    ("shipped-3d-synthetic", "shipped", "synthetic3d/head.nii.gz", "synthetic3d/ventricles.nii.gz",
     "shipped-3d"),
    ("dev-z14-shrink", "development", "mni_axial_z14.png", "mni_axial_z14_ventricles.png",
     "dev-shrink"),
    ("dev-z18-septum", "development", "mni_axial_ventricles.png", "mni_axial_z18_ventricles.png",
     "dev-septum-collapse"),
    ("dev-z14-septum", "development", "mni_axial_z14.png", "mni_axial_z14_ventricles.png",
     "dev-septum-collapse"),
    ("dev-3d-crop", "development", "mni_ventricles_crop.nii.gz",
     "mni_ventricles_crop_ventricles.nii.gz", "dev-3d"),
    ("held-z10-shunt", "held-out", "mni_axial_z10.png", "mni_axial_z10_ventricles.png",
     "held-shrink-shunt"),
    ("held-z24-collapse", "held-out", "mni_axial_z24.png", "mni_axial_z24_ventricles.png",
     "held-collapse"),
    ("held-z10-collapse", "held-out", "mni_axial_z10.png", "mni_axial_z10_ventricles.png",
     "held-collapse"),
    ("held-3d-crop", "held-out", "mni_ventricles_crop.nii.gz",
     "mni_ventricles_crop_ventricles.nii.gz", "held-3d"),
    ("held2-z6-septum", "held-out-2", "mni_axial_z6.png", "mni_axial_z6_ventricles.png",
     "held2-shrink-septum"),
    ("held2-z16-collapse", "held-out-2", "mni_axial_z16.png", "mni_axial_z16_ventricles.png",
     "held2-collapse"),
    ("held2-z26-shrink", "held-out-2", "mni_axial_z26.png", "mni_axial_z26_ventricles.png",
     "held2-shrink"),
]
QUICK = ["dev-z14-shrink", "held-z10-collapse"]


# ---------------------------------------------------------------- reading VTK XML files


def vtk_read(path):
    import vtk

    ext = os.path.splitext(path)[1]
    reader = {
        ".vti": vtk.vtkXMLImageDataReader,
        ".vtp": vtk.vtkXMLPolyDataReader,
        ".vtu": vtk.vtkXMLUnstructuredGridReader,
    }[ext]()
    reader.SetFileName(path)
    reader.Update()
    return reader.GetOutput()


def np_array(a):
    from vtk.util.numpy_support import vtk_to_numpy

    return vtk_to_numpy(a)


class Grid:
    """A truth_tT.vti: arrays as [i, j, k] and the index <-> world maps."""

    def __init__(self, path):
        img = vtk_read(path)
        self.dims = img.GetDimensions()
        self.origin = np.array(img.GetOrigin())
        self.spacing = np.array(img.GetSpacing())
        m = img.GetDirectionMatrix()
        self.direction = np.array([[m.GetElement(r, c) for c in range(3)] for r in range(3)])
        self.arrays = {}
        pd = img.GetPointData()
        for n in range(pd.GetNumberOfArrays()):
            a = pd.GetArray(n)
            v = np_array(a)
            if a.GetNumberOfComponents() == 1:
                v = v.reshape(self.dims[::-1]).transpose(2, 1, 0)
            self.arrays[a.GetName()] = v
        self.is_2d = self.dims[2] == 1

    def to_index(self, world):
        """World points (n, 3) to fractional indices (n, 3)."""
        return ((world - self.origin) @ self.direction) / self.spacing

    def voxel(self):
        return float(self.spacing[0])


def polydata(path):
    """Points (n, 3) and cells (list of index arrays; lines or triangles) of a .vtp."""
    pd = vtk_read(path)
    pts = np_array(pd.GetPoints().GetData()).astype(np.float64)
    cells = []
    for arr in (pd.GetLines(), pd.GetPolys()):
        if arr is None or arr.GetNumberOfCells() == 0:
            continue
        off = np_array(arr.GetOffsetsArray())
        con = np_array(arr.GetConnectivityArray())
        cells += [con[off[c] : off[c + 1]] for c in range(len(off) - 1)]
    return pts, cells


# ---------------------------------------------------------------- geometry


def components(n, cells):
    """Component label of every point, from the cells' shared points."""
    parent = np.arange(n)

    def find(a):
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    for c in cells:
        r0 = find(c[0])
        for p in c[1:]:
            r = find(p)
            if r != r0:
                parent[r] = r0
    return np.array([find(i) for i in range(n)])


def dense_segments(p, segs, step):
    out = [p[np.unique(segs)]] if len(segs) else []
    for a, b in segs:
        n = int(np.ceil(np.linalg.norm(p[b] - p[a]) / step))
        if n > 1:
            t = (np.arange(1, n) / n)[:, None]
            out.append(p[a] + t * (p[b] - p[a]))
    return np.concatenate(out) if out else np.zeros((0, p.shape[1]))


def dense_triangles(p, tris, step):
    out = [p[np.unique(tris)]] if len(tris) else []
    for a, b, c in tris:
        e = max(np.linalg.norm(p[b] - p[a]), np.linalg.norm(p[c] - p[a]),
                np.linalg.norm(p[c] - p[b]))
        n = int(np.ceil(e / step))
        if n > 1:
            u, v = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="ij")
            keep = u + v <= n
            u, v = u[keep] / n, v[keep] / n
            out.append(p[a] + u[:, None] * (p[b] - p[a]) + v[:, None] * (p[c] - p[a]))
    return np.concatenate(out) if out else np.zeros((0, p.shape[1]))


def dense(p, cells, step=0.05):
    """Points along polylines (2-point cells) or on triangles, at most `step` apart."""
    segs = [c for c in cells if len(c) == 2]
    tris = [c for c in cells if len(c) == 3]
    if tris:
        return dense_triangles(p, tris, 2 * step)
    return dense_segments(p, segs, step)


def enclosed(p, cells):
    """|signed area| of closed loops (2D, x-y of index coordinates) or |volume| of a closed
    triangle surface (3D), in index units."""
    if all(len(c) == 2 for c in cells):
        a = sum(p[i, 0] * p[j, 1] - p[j, 0] * p[i, 1] for i, j in cells)
        return abs(0.5 * a)
    v = sum(np.dot(p[a], np.cross(p[b], p[c])) for a, b, c in cells)
    return abs(v / 6.0)


def directed(a, b_tree):
    d, _ = b_tree.query(a)
    return d


# ---------------------------------------------------------------- truth


def truth_boundary(cov, is_2d):
    """Points (index coordinates) and cells of the 1/2 contour of a coverage field."""
    c = np.pad(cov, 1)
    if is_2d:
        pts, cells = [], []
        for loop in measure.find_contours(c[:, :, 1], 0.5):
            base = sum(len(x) for x in pts)
            n = len(loop)
            pts.append(np.column_stack([loop - 1, np.zeros(n)]))
            cells += [np.array([base + i, base + (i + 1) % n]) for i in range(n - 1)]
        if not pts:
            return np.zeros((0, 3)), []
        return np.concatenate(pts), cells
    verts, faces, _, _ = measure.marching_cubes(c, 0.5)
    return verts - 1, [f for f in faces]


# A true part thinner than this (inscribed radius, voxels) is a fragment below what a 3x3
# filter resolves (a tip left by the shrink): not seeded, not required, not measured.
MIN_DEPTH = 1.5


def true_parts(cov):
    """Labels of the true parts (face neighbours, coverage >= 1/2) of inscribed radius at least
    MIN_DEPTH, their count, and the number of thinner fragments."""
    truth = cov >= 0.5
    lab, n = ndi.label(truth)
    depth = ndi.distance_transform_edt(truth)
    keep = np.zeros(n + 1, int)
    k = 0
    for c in range(1, n + 1):
        if depth[lab == c].max() >= MIN_DEPTH:
            k += 1
            keep[c] = k
    return keep[lab], k, n - k


# ---------------------------------------------------------------- meshes


def mesh_quality(path):
    """(worst inverse mean ratio over valid cells, inverted cells) of a .vtu."""
    ug = vtk_read(path)
    p = np_array(ug.GetPoints().GetData()).astype(np.float64)
    cells = ug.GetCells()
    off = np_array(cells.GetOffsetsArray())
    con = np_array(cells.GetConnectivityArray())
    k = int(off[1] - off[0]) if len(off) > 1 else 0
    if len(off) < 2 or not np.all(np.diff(off) == k):
        return float("nan"), -1
    c = con.reshape(-1, k)
    if k == 3:
        a, b, d = p[c[:, 0]], p[c[:, 1]], p[c[:, 2]]
        cr = np.cross(b - a, d - a)
        normal = np.sum(cr, axis=0)
        normal /= np.linalg.norm(normal) or 1.0
        signed = 0.5 * cr @ normal
        l2 = (np.sum((b - a) ** 2, 1) + np.sum((d - a) ** 2, 1) + np.sum((d - b) ** 2, 1))
        imr = l2 / (4 * np.sqrt(3) * np.abs(signed) + 1e-300)
    else:
        a, b, d, e = (p[c[:, i]] for i in range(4))
        signed = np.einsum("ij,ij->i", b - a, np.cross(d - a, e - a)) / 6.0
        l2 = sum(np.sum((x - y) ** 2, 1) for x, y in ((a, b), (a, d), (a, e), (b, d), (b, e),
                                                       (d, e)))
        imr = l2 / (12 * (3 * np.abs(signed)) ** (2.0 / 3.0) + 1e-300)
    sign = 1.0 if np.sum(signed > 0) >= np.sum(signed < 0) else -1.0
    scale = np.median(np.abs(signed)) + 1e-300
    bad = sign * signed <= 1e-12 * scale
    worst = float(np.max(imr[~bad])) if np.any(~bad) else float("nan")
    return worst, int(np.sum(bad))


def pvd_entries(path):
    """(time value, file) of a .pvd."""
    import re

    if not os.path.exists(path):
        return []
    text = open(path).read()
    out = []
    for m in re.finditer(r'timestep="([^"]+)"[^>]*file="([^"]+)"', text):
        out.append((float(m.group(1)), os.path.join(os.path.dirname(path), m.group(2))))
    return out


# ---------------------------------------------------------------- building a phantom


def run(cmd, timeout=None):
    t0 = time.time()
    try:
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
        code, err = r.returncode, (r.stderr.strip() or r.stdout.strip())
    except subprocess.TimeoutExpired:
        code, err = -9, f"timed out after {timeout} s"
    msg = err.splitlines()[-1] if err else ""
    return code, msg, time.time() - t0


def read_mask(path):
    """A base mask (PNG or NIfTI) as an [i, j, k] bool array in ventrack's index order."""
    if path.endswith(".png"):
        from PIL import Image

        # ventrack: column = i, row = j (row 0 first).
        m = np.array(Image.open(path).convert("L")) > 0
        return m.T[:, :, None]
    import nibabel as nib

    return np.asarray(nib.load(path).dataobj) > 0


def base_points(mask):
    """Event points from the base mask: the deepest voxel of the anterior-left, posterior-right
    and leftmost parts (ventrack's j is the PNG row, row 0 the most anterior: anterior = small
    j), and the septum: the midpoint of the closest pair of voxels of the two anterior parts."""
    lab, n = ndi.label(mask)
    dist = ndi.distance_transform_edt(mask)
    parts = []
    for c in range(1, n + 1):
        m = lab == c
        idx = np.argwhere(m)
        deepest = idx[np.argmax(dist[m])]
        parts.append((idx.mean(0), deepest, idx))
    pts = {}
    if not parts:
        return pts
    fmt = lambda v: ",".join(str(int(x)) for x in (v[:2] if mask.shape[2] == 1 else v))
    by_j = sorted(parts, key=lambda p: p[0][1])
    anterior = sorted(by_j[:2], key=lambda p: p[0][0])
    posterior = sorted(by_j[-2:], key=lambda p: p[0][0])
    pts["collapse_anterior_left"] = fmt(anterior[0][1])
    pts["collapse_posterior_right"] = fmt(posterior[-1][1])
    by_i = sorted(parts, key=lambda p: p[0][0])
    pts["collapse_left"] = fmt(by_i[0][1])
    if len(anterior) == 2:
        a, b = anterior[0][2], anterior[1][2]
        d, k = cKDTree(b).query(a)
        i = int(np.argmin(d))
        pts["septum"] = fmt(np.round((a[i] + b[k[i]]) / 2).astype(int))
    else:
        pts["septum"] = fmt(anterior[0][1])
    return pts


def make_phantom(vt, name, image, mask, setting, seed, out, timeout):
    """Writes the series into out/series; returns (ok, message, base mask path)."""
    img = os.path.join(DATA, image)
    series = os.path.join(out, "series")
    extra = []
    if mask == "keep2":
        # The shipped 2D demo's base: the two largest dark parts (the occipital horns).
        mask = os.path.join(out, "base_ventricles.png")
        brain = os.path.join(out, "base_brain.png")
        code, msg, _ = run([vt, "segment", img, "--threshold", "120", "--keep", "2", "--out",
                            mask, "--brain-out", brain, "--brain-threshold", "30",
                            "--brain-closing", "2", "-q"])
        if code:
            return False, f"segment: {msg}", mask
        extra = ["--brain", brain]
    else:
        mask = os.path.join(DATA, mask)
        if img.endswith(".png"):
            brain = os.path.join(out, "base_brain.png")
            code, msg, _ = run([vt, "segment", img, "--threshold", "120", "--out",
                                os.path.join(out, "unused.png"), "--brain-out", brain,
                                "--brain-threshold", "30", "--brain-closing", "2", "-q"])
            if code:
                return False, f"segment: {msg}", mask
            extra = ["--brain", brain]
    pts = base_points(read_mask(mask))
    args = SETTINGS[setting].format(**pts).split()
    cmd = [vt, "phantom", img, "--mask", mask, "--out", series, "--force", "--seed", str(seed),
           "-q"] + extra + args
    code, msg, _ = run(cmd, timeout)
    with open(os.path.join(out, "phantom_command.txt"), "w") as f:
        f.write(" ".join(cmd) + "\n")
    return code == 0, msg, mask


def seeds_for(base, cov):
    """One seed per base part (the deepest true voxel nearest to it), plus one per true part
    that holds none; fragments (see MIN_DEPTH) get none; as [i, j(, k)] lists."""
    lab_b, nb = ndi.label(base)
    _, near = ndi.distance_transform_edt(lab_b == 0, return_indices=True)
    owner = lab_b[tuple(near)]
    lab_t, nt, _ = true_parts(cov)
    truth = lab_t > 0
    depth = ndi.distance_transform_edt(cov >= 0.5)
    seeds = []
    for c in range(1, nb + 1):
        m = truth & (owner == c)
        if m.any():
            seeds.append(np.unravel_index(np.argmax(np.where(m, depth, -1)), m.shape))
    seeded = {lab_t[s] for s in seeds}
    for c in range(1, nt + 1):
        if c not in seeded:
            m = lab_t == c
            seeds.append(np.unravel_index(np.argmax(np.where(m, depth, -1)), m.shape))
    d3 = cov.shape[2] > 1
    return [[int(s[0]), int(s[1])] + ([int(s[2])] if d3 else []) for s in seeds]


def write_scenario(out, name, base, halfway):
    series = os.path.join(out, "series")
    ext = "png" if os.path.exists(os.path.join(series, "image_t0.png")) else "nii.gz"
    g0 = Grid(os.path.join(series, "truth_t0.vti"))
    # Brain above the background where the image has one (slices, the synthetic head); a crop
    # inside the brain has none: the default (Otsu's) then.
    brain = ["brain_threshold = 30"] if g0.arrays["image"].min() < 30 else []
    lines = [f'name = "{name}"', 'description = "track_suite phantom"', 'output = "run"', ""]
    for t, time_value in enumerate(TIMES):
        cov = Grid(os.path.join(series, f"truth_t{t}.vti")).arrays["coverage"]
        seeds = seeds_for(base, cov)
        lines += [
            "[[scans]]",
            f'file = "series/image_t{t}.{ext}"',
            f"time = {time_value}",
            "filter = 3",
            f"threshold = {halfway:.3f}",
            f"seeds = {seeds}",
            *brain,
            f'truth = "series/ventricles_t{t}.{ext}"',
            "",
        ]
    path = os.path.join(out, "scenario.toml")
    with open(path, "w") as f:
        f.write("\n".join(lines))
    return path


# ---------------------------------------------------------------- measuring one time


def measure_time(run_dir, series, t, truth_row):
    g = Grid(os.path.join(series, f"truth_t{t}.vti"))
    cov_all = g.arrays["coverage"].astype(np.float64)
    lab, nt, fragments = true_parts(cov_all)
    # The true boundary without the fragments (a part below the scan's resolution): every rim
    # voxel (coverage below 1/2) belongs to the nearest true part, fragments included, and only
    # the kept parts' voxels are measured.
    any_part = cov_all >= 0.5
    _, near = ndi.distance_transform_edt(~any_part, return_indices=True)
    owner = lab[tuple(near)] if nt else np.zeros_like(lab)
    cov = np.where(owner > 0, cov_all, 0.0)
    h = g.voxel()
    bpath = os.path.join(run_dir, f"boundary_{t:03d}.vtp")
    if not os.path.exists(bpath):
        return None
    pts, cells = polydata(bpath)
    ip = g.to_index(pts)
    if g.is_2d:
        ip[:, 2] = 0.0
    tp, tc = truth_boundary(cov, g.is_2d)
    bp, bc = truth_boundary(g.arrays["brain"].astype(np.float64), g.is_2d)
    t_dense = dense(tp, tc)
    t_tree = cKDTree(t_dense)
    b_tree = cKDTree(dense(bp, bc, 0.25)) if len(bp) else None
    comp = components(len(ip), cells)
    vent_cells, n_vent, volume = [], 0, 0.0
    for r in np.unique(comp):
        cc = [c for c in cells if comp[c[0]] == r]
        sample = ip[np.unique(np.concatenate(cc))]
        dv = np.median(t_tree.query(sample)[0])
        db = np.median(b_tree.query(sample)[0]) if b_tree is not None else np.inf
        if dv <= db:
            vent_cells += cc
            n_vent += 1
            volume += enclosed(ip, cc)
    res = {"tracked": n_vent, "true": nt, "fragments": fragments}
    if not vent_cells:
        res.update(mean=np.inf, hausdorff=np.inf, area_err=-1.0, all_tracked=False)
        return res
    v_dense = dense(ip, vent_cells)
    v_tree = cKDTree(v_dense)
    d1 = t_tree.query(v_dense)[0]
    d2 = v_tree.query(t_dense)[0]
    res["mean"] = 0.5 * (d1.mean() + d2.mean())
    res["hausdorff"] = max(d1.max(), d2.max())
    true_measure = float(truth_row["coverage"]) / (h ** (2 if g.is_2d else 3))
    res["area_err"] = volume / true_measure - 1.0
    # Every true part: its boundary within 2 voxels of the tracked boundary.
    ok = n_vent == nt
    for c in range(1, nt + 1):
        pp, pc = truth_boundary(np.where(owner == c, cov, 0.0), g.is_2d)
        if len(pp) == 0 or v_tree.query(dense(pp, pc))[0].max() > ACCEPT["hausdorff"]:
            ok = False
    res["all_tracked"] = ok
    # The fragments are not judged, but how far the tracked boundary is from them is said.
    if fragments:
        fp, fc = truth_boundary(np.where(owner == 0, cov_all, 0.0), g.is_2d)
        if len(fp):
            res["fragment_far"] = float(v_tree.query(dense(fp, fc))[0].max())
    return res


def mesh_rows(run_dir):
    """Per time index: (worst IMR of the mesh at that time, inverted cells of the files of the
    steps up to it)."""
    times = pvd_entries(os.path.join(run_dir, "times.pvd"))
    files = pvd_entries(os.path.join(run_dir, "series.pvd")) + pvd_entries(
        os.path.join(run_dir, "deformed.pvd"))
    inverted = {}
    for tv, f in files:
        if f not in inverted and os.path.exists(f):
            inverted[f] = (tv, mesh_quality(f)[1])
    out, prev = [], -np.inf
    for tv, f in times:
        worst, inv = mesh_quality(f) if os.path.exists(f) else (np.nan, -1)
        inv_steps = sum(n for (v, n) in inverted.values() if prev < v <= tv and n > 0)
        out.append((worst, inv + inv_steps))
        prev = tv
    return out


# ---------------------------------------------------------------- the suite


def one_phantom(a, vt, entry, seed):
    name, group, image, mask, setting = entry
    out = os.path.join(a.out, f"{name}-s{seed}")
    os.makedirs(out, exist_ok=True)
    ok, msg, mask_path = make_phantom(vt, name, image, mask, setting, seed, out, a.timeout)
    label = f"{name}-s{seed}"
    if not ok:
        return [dict(phantom=label, group=group, time="-", verdict="FAIL",
                     note=f"phantom: {msg}")], {"code": None, "msg": msg}
    series = os.path.join(out, "series")
    with open(os.path.join(series, "truth.csv")) as f:
        rows = list(csv.reader(f))
    head = rows[0]
    truth = [dict(zip(head, r)) for r in rows[1:]]
    cov_key = [k for k in head if k.startswith("ventricles_coverage")][0]
    for r in truth:
        r["coverage"] = r[cov_key]
    base = read_mask(mask_path)
    scen = write_scenario(out, label, base, float(truth[0]["halfway"]))
    code, msg, secs = run([vt, "run", scen, "--force", "-q"], a.timeout)
    run_dir = os.path.join(out, "run")
    meshes = mesh_rows(run_dir) if os.path.isdir(run_dir) else []
    is_2d = image.endswith(".png")
    table = []
    for t in range(len(TIMES)):
        m = measure_time(run_dir, series, t, truth[t]) if os.path.isdir(run_dir) else None
        row = dict(phantom=label, group=group, time=t)
        if m is None:
            row.update(verdict="FAIL", note=f"not reached (exit {code}: {msg})")
            table.append(row)
            continue
        worst, inv = meshes[t] if t < len(meshes) else (np.nan, -1)
        row.update(m, imr=worst, inverted=inv)
        imr_lim = ACCEPT["imr2"] if is_2d else ACCEPT["imr3"]
        fails = []
        if not m["mean"] <= ACCEPT["mean"]:
            fails.append("mean")
        if not m["hausdorff"] <= ACCEPT["hausdorff"]:
            fails.append("hausdorff")
        if not abs(m["area_err"]) <= ACCEPT["area"]:
            fails.append("area")
        if not m["all_tracked"]:
            fails.append("parts")
        if not worst < imr_lim:
            fails.append("imr")
        if inv != 0:
            fails.append("inverted")
        row["verdict"] = "PASS" if not fails else "FAIL"
        row["note"] = ",".join(fails)
        table.append(row)
    return table, {"code": code, "msg": msg, "secs": secs}


def fmt_row(r):
    def f(k, spec):
        v = r.get(k)
        return format(v, spec) if isinstance(v, (int, float, np.floating)) else "-"

    parts = f"{r['true']}/{r['tracked']}" if "true" in r else "-"
    if r.get("fragments"):
        parts += f"+{r['fragments']}f"
    far = r.get("fragment_far")
    note = r.get("note", "")
    if far is not None:
        note = (note + " " if note else "") + f"(fragments up to {far:.1f} from the tracked)"
    return (f"{r['phantom']:<28} {r['group']:<11} {str(r['time']):>2} {f('mean', '7.3f')} "
            f"{f('hausdorff', '7.2f')} {f('area_err', '+8.2%')} {parts:>6} {f('imr', '6.2f')} "
            f"{f('inverted', '4d')} {r['verdict']:<4} {note}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ventrack", default=os.path.join(ROOT, "target", "release", "ventrack"))
    ap.add_argument("--out", default=os.path.join(tempfile.gettempdir(), "ventrack-suite"))
    ap.add_argument("--quick", action="store_true", help="two 2D phantoms only")
    ap.add_argument("--seeds", default="1", help="comma-separated noise seeds")
    ap.add_argument("--set", default="", help="only this set (shipped, development, held-out, held-out-2)")
    ap.add_argument("--only", default="", help="comma-separated phantom names")
    ap.add_argument("--timeout", type=float, default=900.0, help="seconds per ventrack call")
    a = ap.parse_args()
    vt = os.path.abspath(a.ventrack)
    if not os.path.exists(vt):
        sys.exit(f"{vt}: no ventrack binary (cargo build --release)")
    chosen = [p for p in PHANTOMS if (not a.quick or p[0] in QUICK)
              and (not a.set or p[1] == a.set) and (not a.only or p[0] in a.only.split(","))]
    seeds = [int(s) for s in a.seeds.split(",") if s.strip()]
    os.makedirs(a.out, exist_ok=True)
    print(f"{'phantom':<28} {'set':<11} {'t':>2} {'mean':>7} {'haus':>7} {'area':>8} "
          f"{'parts':>6} {'imr':>6} {'inv':>4} verdict")
    all_rows, runs = [], []
    for entry in chosen:
        # A setting without noise is the same series for every seed.
        for seed in seeds if "--noise" in SETTINGS[entry[4]] else seeds[:1]:
            rows, info = one_phantom(a, vt, entry, seed)
            for r in rows:
                print(fmt_row(r), flush=True)
            all_rows += rows
            runs.append((f"{entry[0]}-s{seed}", entry[1], info))
    print("\nruns (parts = true/tracked ventricle components):")
    for name, group, info in runs:
        secs = info.get("secs")
        took = f"{secs:.1f} s" if secs is not None else "-"
        print(f"  {name:<28} {group:<11} exit {info['code']} in {took}: {info['msg'][:160]}")
    print("\nsummary:")
    for group in ("shipped", "development", "held-out", "held-out-2"):
        rows = [r for r in all_rows if r["group"] == group]
        if not rows:
            continue
        passed = sum(r["verdict"] == "PASS" for r in rows)
        names = {r["phantom"] for r in rows}
        whole = sum(all(r["verdict"] == "PASS" for r in rows if r["phantom"] == n)
                    for n in names)
        print(f"  {group:<11} rows {passed}/{len(rows)} PASS, phantoms {whole}/{len(names)} PASS")
    with open(os.path.join(a.out, "suite.csv"), "w", newline="") as f:
        keys = ["phantom", "group", "time", "mean", "hausdorff", "area_err", "true", "tracked",
                "fragments", "fragment_far", "all_tracked", "imr", "inverted", "verdict", "note"]
        w = csv.DictWriter(f, fieldnames=keys, extrasaction="ignore")
        w.writeheader()
        w.writerows(all_rows)
    print(f"\ntable written to {os.path.join(a.out, 'suite.csv')}")


if __name__ == "__main__":
    main()
