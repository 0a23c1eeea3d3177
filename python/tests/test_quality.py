"""quality and improve against `ventrack quality` and `ventrack improve` on the shipped meshes."""

import json

import numpy as np
import pytest

import ventrack
from conftest import MESHES, read

SHIPPED = sorted(MESHES.glob("*.vtk.gz"))


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.name)
def test_quality_matches_cli(cli, tmp_path, path):
    pts, cells, _, _ = read(path)
    out = tmp_path / "q.vtu"
    r = cli("quality", path, "--json", "--write", out)
    stats = json.loads(r.stdout)["stats"]
    q = ventrack.quality(pts, cells)
    import meshio

    ref = np.asarray(meshio.read(out).cell_data["inverse_mean_ratio"][0]).ravel()
    assert q.shape == ref.shape and q.dtype == np.float64
    np.testing.assert_allclose(q, ref, rtol=0, atol=1e-12)
    mine = ventrack.quality_stats(pts, cells)
    for k in ("cells", "inverted", "histogram"):
        assert mine[k] == stats[k]
    for k in ("min", "avg", "rms", "max", "std", "min_angle", "max_angle"):
        assert abs(mine[k] - stats[k]) <= 1e-12 * max(1.0, abs(stats[k])), k


def test_quality_of_equilateral_triangle_is_one():
    pts = np.array([[0.0, 0.0], [1.0, 0.0], [0.5, np.sqrt(3) / 2]])
    q = ventrack.quality(pts, [[0, 1, 2]])
    assert abs(q[0] - 1.0) < 1e-12


@pytest.mark.parametrize("method", ["newton", "ps", "all"])
def test_improve_matches_cli_bit_for_bit(cli, tmp_path, annulus, method):
    pts, cells, fixed, _ = annulus
    out = tmp_path / "out.vtk"
    cli("improve", MESHES / "annulus2d_perturbed.vtk.gz", out, "--method", method, "--quiet")
    ref, ref_cells, _, _ = read(out)
    new, report = ventrack.improve(pts, cells, fixed, method=method)
    assert new.shape == ref.shape
    assert np.array_equal(new, ref), f"max difference {np.abs(new - ref).max()}"
    assert report["quality"]["inverted"] == 0
    assert (report["newton"] is not None) == (method != "ps")
    # Fixed vertices stay exactly where they were.
    assert np.array_equal(new[fixed != 0], pts[fixed != 0])


def test_improve_3d_matches_cli(cli, tmp_path, cube):
    pts, cells, fixed, _ = cube
    out = tmp_path / "out.vtk"
    cli("improve", MESHES / "cube_cavity3d_perturbed.vtk.gz", out, "--method", "newton", "--quiet")
    ref, _, _, _ = read(out)
    new, report = ventrack.improve(pts, cells, fixed, method="newton")
    assert np.array_equal(new, ref)
    assert report["newton"]["f_after"] <= report["newton"]["f_before"]


def test_improve_without_fixed_keeps_the_boundary(annulus):
    pts, cells, _, _ = annulus
    new, _ = ventrack.improve(pts, cells, tol=1e-4)
    moved = np.any(new != pts, axis=1)
    assert moved.any()
    # The annulus' boundary vertices (on the two circles) never move.
    r = np.linalg.norm(pts, axis=1)
    assert not moved[np.isclose(r, r.min()) | np.isclose(r, r.max())].any()


def test_threads_can_be_set(annulus):
    pts, cells, fixed, _ = annulus
    ventrack.set_threads(1)
    try:
        assert ventrack.threads() == 1
        a, _ = ventrack.improve(pts, cells, fixed)
    finally:
        ventrack.set_threads(0)
    b, _ = ventrack.improve(pts, cells, fixed)
    assert np.array_equal(a, b)
