"""femwarp against `ventrack warp`, and the exact reproduction of an affine boundary map."""

import numpy as np
import pytest

import ventrack
from conftest import MESHES, read


def write_targets(path, ids, targets):
    with open(path, "w") as f:
        f.write("id,x,y\n")
        for i, (x, y) in zip(ids, targets):
            f.write(f"{i},{float(x)!r},{float(y)!r}\n")


def twist(pts, ids, angle):
    """Rotates the inner circle's vertices by `angle`; the outer circle stays."""
    p = pts[ids].copy()
    r = np.linalg.norm(p, axis=1)
    inner = r < 0.5 * (r.min() + r.max())
    c, s = np.cos(angle), np.sin(angle)
    p[inner] = p[inner] @ np.array([[c, s], [-s, c]])
    return p


@pytest.mark.parametrize("improve", ["none", "newton"])
def test_steps_match_cli(cli, tmp_path, annulus_unperturbed, improve):
    import meshio

    pts, cells, fixed, _ = annulus_unperturbed
    ids = np.flatnonzero(fixed)
    target = twist(pts, ids, 0.2)
    csv = tmp_path / "t.csv"
    write_targets(csv, ids, target)
    out = tmp_path / "out"
    cli("warp", "--mesh", MESHES / "annulus2d_unperturbed.vtk.gz", "--targets", csv,
        "--out", out, "--improve", improve, "--quiet")
    steps = ventrack.femwarp(pts, cells, ids, target, improve=improve, deformed=True)
    files = sorted(out.glob("series_*.vtu"))
    assert len(steps) == len(files) >= 2, "the twist should need halvings"
    for (p, info), f in zip(steps, files):
        ref = np.asarray(meshio.read(f).points)[:, :2]
        assert np.array_equal(p, ref), f.name
        raw = np.asarray(meshio.read(out / f.name.replace("series", "deformed")).points)[:, :2]
        assert np.array_equal(info["deformed_points"], raw)
    table = (out / "quality.csv").read_text().splitlines()
    assert len(table) == len(steps) + 1
    header = table[0].split(",")
    for line, (_, info) in zip(table[1:], steps):
        row = dict(zip(header, line.split(",")))
        assert int(row["step"]) == info["step"]
        assert int(row["halvings"]) == info["halvings"]
    assert np.array_equal(steps[-1][0][ids], target)


@pytest.mark.parametrize("mode", ["small-step", "fixed"])
def test_affine_map_reproduced(annulus_unperturbed, mode):
    pts, cells, fixed, _ = annulus_unperturbed
    ids = np.flatnonzero(fixed)
    a = np.array([[1.1, 0.2], [-0.1, 0.9]])
    b = np.array([0.3, -0.2])
    steps = ventrack.femwarp(pts, cells, ids, pts[ids] @ a.T + b, mode=mode)
    assert len(steps) >= 1
    np.testing.assert_allclose(steps[-1][0], pts @ a.T + b, rtol=0, atol=1e-9)


def test_affine_map_3d(cube):
    pts, cells, fixed, _ = cube
    ids = np.flatnonzero(fixed)
    a = np.array([[1.05, 0.1, 0.0], [0.0, 0.95, 0.05], [0.02, 0.0, 1.1]])
    steps = ventrack.femwarp(pts, cells, ids, pts[ids] @ a.T)
    np.testing.assert_allclose(steps[-1][0], pts @ a.T, rtol=0, atol=1e-9)


def test_several_targets_and_order_of_boundary_ids(annulus_unperturbed):
    pts, cells, fixed, _ = annulus_unperturbed
    ids = np.flatnonzero(fixed)
    t1 = pts[ids] * 1.05
    t2 = pts[ids] * 1.1
    perm = np.random.default_rng(1).permutation(len(ids))
    steps = ventrack.femwarp(pts, cells, ids[perm], [t1[perm], t2[perm]])
    same = ventrack.femwarp(pts, cells, ids, [t1, t2])
    assert len(steps) == len(same)
    for (p, _), (q, _) in zip(steps, same):
        assert np.array_equal(p, q)
    np.testing.assert_allclose(steps[-1][0], pts * 1.1, atol=1e-9)
    assert steps[-1][1]["target"] == 2


@pytest.mark.parametrize("threads", [0, 1])
def test_ctrl_c_stops_femwarp(annulus_unperturbed, threads):
    import _thread
    import threading
    import time

    pts, cells, fixed, _ = annulus_unperturbed
    ids = np.flatnonzero(fixed)
    target = twist(pts, ids, 0.6)
    ventrack.set_threads(threads)
    try:
        t0 = time.perf_counter()
        steps = ventrack.femwarp(pts, cells, ids, target)
        whole = time.perf_counter() - t0
        timer = threading.Timer(whole / 4, _thread.interrupt_main)
        timer.start()
        t0 = time.perf_counter()
        with pytest.raises(KeyboardInterrupt):
            for _ in range(5):
                ventrack.femwarp(pts, cells, ids, target)
        timer.join()
        # Stopped part way through the first call, not after it.
        assert time.perf_counter() - t0 < 0.9 * whole + 0.5, (whole, len(steps))
    finally:
        ventrack.set_threads(0)
