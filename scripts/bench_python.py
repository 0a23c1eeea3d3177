"""Times ventrack.improve (the Python bindings) against `ventrack improve` on the shipped annulus.

The CLI prints its optimizer time (`time: X s`); the bindings report the same span as
`report["seconds"]`, and the wall time of the whole Python call adds the argument checks and
the array conversions. Prints the best of --repeat runs of each and their ratio.
Usage: .venv/bin/python scripts/bench_python.py [--repeat N] [--method newton]
"""

import argparse
import gzip
import os
import pathlib
import re
import subprocess
import tempfile
import time

import meshio
import numpy as np

import ventrack

ROOT = pathlib.Path(__file__).resolve().parents[1]
MESH = ROOT / "data" / "meshes" / "annulus2d_perturbed.vtk.gz"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--method", default="newton")
    a = ap.parse_args()
    exe = os.environ.get("VENTRACK", str(ROOT / "target" / "release" / "ventrack"))
    with tempfile.TemporaryDirectory() as tmp:
        plain = pathlib.Path(tmp) / "in.vtk"
        plain.write_bytes(gzip.decompress(MESH.read_bytes()))
        m = meshio.read(plain)
        pts = np.ascontiguousarray(m.points[:, :2])
        cells = m.get_cells_type("triangle")
        fixed = np.asarray(m.point_data["fixed"]).ravel()
        cli = []
        for _ in range(a.repeat):
            r = subprocess.run([exe, "improve", MESH, pathlib.Path(tmp) / "out.vtk", "--method", a.method],
                               capture_output=True, text=True, check=True)
            cli.append(float(re.search(r"time: ([0-9.]+) s", r.stdout).group(1)))
    inner, wall = [], []
    for _ in range(a.repeat):
        t = time.perf_counter()
        _, report = ventrack.improve(pts, cells, fixed, method=a.method)
        wall.append(time.perf_counter() - t)
        inner.append(report["seconds"])
    best = min(cli)
    print(f"annulus2d_perturbed, improve --method {a.method}, best of {a.repeat}, {ventrack.threads()} threads")
    print(f"CLI optimizer time        {best:.4f} s")
    print(f"bindings optimizer time   {min(inner):.4f} s  (ratio {min(inner) / best:.3f})")
    print(f"bindings whole call       {min(wall):.4f} s  (ratio {min(wall) / best:.3f})")


if __name__ == "__main__":
    main()
