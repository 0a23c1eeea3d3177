"""Benchmark: ventrack's 2D meshing against Triangle on the same domains, in the same run.

Runs `cargo bench --bench mesh2d` (release), which times `meshing::triangulate` on a disk with
an elliptical hole at about 100k and 1M triangles and writes each domain as CSV; then times
Triangle (`pq30a<A>`, boundary split, and `pq30a<A>Y`, boundary kept) on those CSVs with the
same area limit, best of the same number of repetitions. Prints sizes, times and ratios.

Usage: python scripts/bench_mesh2d_peers.py [--quick]
"""

import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np
import triangle

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from mesh2d_domains import area_switch, quality  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def load_csv(path):
    d = np.loadtxt(path, delimiter=",", skiprows=1)
    labels = d[:, 0]
    _, first = np.unique(labels, return_index=True)
    return [d[labels == labels[i], 1:] for i in sorted(first)]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="only the 100k case")
    ap.add_argument("--binary", help="an already built mesh2d bench binary to run instead of cargo bench")
    args = ap.parse_args()
    quick = ["--quick"] if args.quick else []
    cmd = [args.binary] + quick if args.binary else ["cargo", "bench", "--bench", "mesh2d", "--"] + quick
    out = subprocess.run(cmd, cwd=ROOT, check=True, capture_output=True, text=True).stdout
    results = [json.loads(l) for l in out.splitlines() if l.startswith("{")]
    print("| case | boundary | ventrack verts | cells | time s | Triangle switches | verts | cells | time s | time ratio | time per cell ratio | avg imr ventrack/Triangle |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in results:
        loops = load_csv(r["csv"])
        vertices = np.vstack(loops)
        segs, off = [], 0
        for l in loops:
            n = len(l)
            segs += [[off + i, off + (i + 1) % n] for i in range(n)]
            off += n
        pslg = dict(vertices=vertices, segments=np.array(segs), holes=np.array([[0.1, 0.0]]))
        sw = "pq%ga%s" % (r["min_angle"], area_switch(r["max_area"])) + ("" if r["split"] else "Y")
        best, tri = float("inf"), None
        for _ in range(r["reps"]):
            t0 = time.perf_counter()
            tri = triangle.triangulate(pslg, sw)
            best = min(best, time.perf_counter() - t0)
        tq = quality(tri["vertices"], tri["triangles"])[0].mean()
        nt = len(tri["triangles"])
        ratio = r["seconds"] / best
        per_cell = (r["seconds"] / r["cells"]) / (best / nt)
        print(f"| {r['case']} | {'split' if r['split'] else 'kept'} | {r['vertices']} | {r['cells']} | {r['seconds']:.4f} | {sw} | {len(tri['vertices'])} | {nt} | {best:.4f} | {ratio:.2f} | {per_cell:.2f} | {r['avg_imr']:.5f} / {tq:.5f} |")
    print("time ratio = ventrack / Triangle (best of the same repetitions, same input, same run)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
