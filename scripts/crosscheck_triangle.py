"""Cross-check `ventrack mesh` against Triangle (PyPI `triangle`) on the same domains.

Domains: a unit disk with an elliptical hole, and a brain-like slice with two ventricles. Each
is meshed at 30 degrees with the same area limit by Triangle (`pq30a<A>`, boundary segments may
be split, against `ventrack mesh --split-boundary`) and with the boundary kept (`pq30a<A>Y`,
against ventrack's default). Prints vertices, cells, angles, inverse mean ratio min/avg/max and
time side by side. Fails (exit 1) when ventrack's average inverse mean ratio is more than 2%
above Triangle's, the cell counts are not comparable (within 25%), the areas differ, an input
point moved, a cell is inverted, or (with splitting) an angle is below the bound.

Usage: python scripts/crosscheck_triangle.py [--ventrack PATH]
(default: $VENTRACK, else target/release/ventrack, else target/debug/ventrack)
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import meshio
import numpy as np
import triangle

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from mesh2d_domains import (  # noqa: E402
    area_switch,
    brain_slice,
    disk_with_elliptical_hole,
    pslg,
    quality,
    write_csv,
)

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MIN_ANGLE = 30.0


def find_ventrack(arg):
    for cand in [arg, os.environ.get("VENTRACK")]:
        if cand:
            return cand
    for profile in ["release", "debug"]:
        p = os.path.join(ROOT, "target", profile, "ventrack")
        if os.path.exists(p):
            return p
    sys.exit("ventrack binary not found: build it (cargo build --release) or pass --ventrack")


def run_ventrack(exe, csv, area, split, tmp, tag):
    out = os.path.join(tmp, tag + ".vtu")
    rep = os.path.join(tmp, tag + ".json")
    cmd = [exe, "mesh", "--boundary", csv, "--out", out, "--report", rep, "-q",
           "--min-angle", str(MIN_ANGLE), "--max-area", repr(float(area)), "--grade", "0"]
    if split:
        cmd.append("--split-boundary")
    subprocess.run(cmd, check=True)
    m = meshio.read(out)
    with open(rep) as f:
        report = json.load(f)
    return m.points[:, :2], m.cells_dict["triangle"], report


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ventrack")
    args = ap.parse_args()
    exe = find_ventrack(args.ventrack)
    cases = [
        ("disk+ellipse", *disk_with_elliptical_hole(0.02), 0.02),
        ("brain slice", *brain_slice(1.5), 1.5),
    ]
    rows, failures = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for name, loops, holes, h in cases:
            csv = os.path.join(tmp, name.replace(" ", "_").replace("+", "_") + ".csv")
            write_csv(csv, loops)
            inp = np.vstack(loops)
            area = np.sqrt(3.0) / 4.0 * h * h
            for split in [True, False]:
                sw = "pq%ga%s" % (MIN_ANGLE, area_switch(area)) + ("" if split else "Y")
                t0 = time.perf_counter()
                tri = triangle.triangulate(pslg(loops, holes), sw)
                t_tri = time.perf_counter() - t0
                tp, tt = tri["vertices"], tri["triangles"]
                tq, tlo, thi, tdet = quality(tp, tt)
                tag = name[:5] + ("_split" if split else "_keep")
                vp, vt, rep = run_ventrack(exe, csv, area, split, tmp, tag)
                vq, vlo, vhi, vdet = quality(vp, vt)
                mode = "split" if split else "keep"
                rows.append((name, "Triangle " + sw, len(tp), len(tt), tlo, thi, tq.min(), tq.mean(), tq.max(), t_tri))
                rows.append((name, "ventrack " + mode, len(vp), len(vt), vlo, vhi, vq.min(), vq.mean(), vq.max(), rep["seconds"]))
                label = f"{name} ({mode})"
                if vq.mean() > 1.02 * tq.mean():
                    failures.append(f"{label}: avg inverse mean ratio {vq.mean():.5f} > 1.02 x Triangle's {tq.mean():.5f}")
                if not 0.75 <= len(vt) / len(tt) <= 1.0 / 0.75:
                    failures.append(f"{label}: {len(vt)} cells vs Triangle's {len(tt)}")
                va, ta = 0.5 * vdet.sum(), 0.5 * np.abs(tdet).sum()
                if abs(va - ta) > 1e-9 * ta:
                    failures.append(f"{label}: area {va} vs Triangle's {ta}")
                if (vdet <= 0).any():
                    failures.append(f"{label}: {(vdet <= 0).sum()} cells not counter-clockwise")
                if not np.array_equal(vp[: len(inp)], inp):
                    failures.append(f"{label}: the input points are not the first mesh points, unchanged")
                if split and vlo < MIN_ANGLE - 1e-6:
                    failures.append(f"{label}: min angle {vlo:.3f} < {MIN_ANGLE}")
                if not split and rep["small_angles"]["interior"] > 0:
                    failures.append(f"{label}: {rep['small_angles']['interior']} small angles not explained")
    head = ("domain", "mesher", "verts", "cells", "min ang", "max ang", "imr min", "imr avg", "imr max", "time s")
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for r in rows:
        print("| %s | %s | %d | %d | %.2f | %.2f | %.4f | %.5f | %.4f | %.4f |" % r)
    for i in range(0, len(rows), 2):
        t, v = rows[i], rows[i + 1]
        print(f"{v[0]:>13} {v[1]:<15} avg imr ratio {v[7] / t[7]:.4f}, cells ratio {v[3] / t[3]:.3f}, time ratio {v[9] / t[9]:.2f}")
    if failures:
        print("FAILED:\n  " + "\n  ".join(failures))
        return 1
    print("crosscheck_triangle: OK")
    return 0


if __name__ == "__main__":
    sys.exit(main())
