#!/usr/bin/env python3
"""Peers of benches/vtu_write.rs on the same mesh in the same run: meshio write (binary, zlib
and uncompressed) and pyvista save (its default zlib, and uncompressed) of the mesh ventrack
wrote, with the same arrays. Usage: bench_vtu_write_peers.py VENTRACK.json (written by the
benchmark). Prints each time and size and the ratio peer / ventrack (> 1: ventrack faster)."""
import json
import os
import sys
import tempfile
import time

import meshio
import pyvista as pv


def median_time(f, reps=5):
    t = []
    for _ in range(reps):
        s = time.perf_counter()
        f()
        t.append(time.perf_counter() - s)
    return sorted(t)[len(t) // 2]


def main():
    ours = json.load(open(sys.argv[1]))
    m = meshio.read(ours["file_raw"])
    grid = pv.read(ours["file_raw"])
    assert len(m.points) == ours["points"], (len(m.points), ours["points"])
    rows = []
    with tempfile.TemporaryDirectory() as d:
        out = os.path.join(d, "peer.vtu")

        def run(label, f, kind, reps=5):
            t = median_time(f, reps)
            rows.append((label, t, os.path.getsize(out), kind))

        run("meshio write, binary, zlib", lambda: meshio.write(out, m, binary=True, compression="zlib"), "zlib")
        run("meshio write, binary, uncompressed", lambda: meshio.write(out, m, binary=True, compression=None), "raw")
        run("pyvista save, binary, zlib (default)", lambda: grid.save(out, binary=True), "zlib", 3)
        try:
            run("pyvista save, binary, uncompressed",
                lambda: grid.save(out, binary=True, compression=None), "raw", 3)
        except TypeError:
            pass
    print(f"{ours['points']} points, {ours['cells']} cells")
    print(f"| writer | time (s) | size (bytes) | peer / ventrack ({'same compression'}) |")
    print("|---|---|---|---|")
    for kind in ["zlib", "raw"]:
        print(f"| ventrack, {kind} | {ours['write_' + kind]:.4f} | {ours['size_' + kind]} | 1 |")
    for label, t, size, kind in rows:
        print(f"| {label} | {t:.4f} | {size} | {t / ours['write_' + kind]:.2f} |")


if __name__ == "__main__":
    main()
