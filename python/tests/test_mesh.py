"""triangulate, mesh_from_mask, chan_vese, and the meshio / pyvista conversions."""

import numpy as np
import pytest

import ventrack


def circle(n, r, cw=False):
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    if cw:
        t = -t
    return np.column_stack([r * np.cos(t), r * np.sin(t)])


def test_triangulate_annulus():
    outer, inner = circle(64, 2.0), circle(32, 1.0, cw=True)
    mesh, report = ventrack.triangulate([outer, inner], min_angle=25)
    assert mesh.dim == 2 and mesh.cells.shape[1] == 3
    # The loops' points come first, in order; they are prescribed.
    assert np.array_equal(mesh.points[:64], outer)
    assert np.array_equal(mesh.points[64:96], inner)
    assert (mesh.boundary_id[:96] > 0).all()
    q = ventrack.quality(mesh.points, mesh.cells)
    assert q.max() < 2.0 and report["cells"] == len(mesh.cells)
    area = np.pi * (4 - 1)
    assert abs(ventrack.quality_stats(mesh.points, mesh.cells)["cells"] - len(mesh.cells)) == 0
    tri = mesh.points[mesh.cells]
    e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    a = 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]).sum()
    assert abs(a - area) < 0.05 * area


def test_triangulate_fix_orientation():
    with pytest.raises(ValueError):
        ventrack.triangulate([circle(40, 2.0), circle(20, 1.0)])
    mesh, _ = ventrack.triangulate([circle(40, 2.0, cw=True), circle(20, 1.0)], fix_orientation=True)
    assert len(mesh.cells) > 0


def test_mesh_from_mask_2d():
    mask = np.zeros((40, 30))
    mask[5:35, 5:25] = 1
    mask[15:22, 12:18] = 0
    mesh, report = ventrack.mesh_from_mask(mask, spacing=(0.5, 0.5))
    assert mesh.dim == 2 and report["dimension"] == 2
    x = mesh.points
    assert x[:, 0].max() <= 20 and x[:, 1].max() <= 15
    assert ventrack.quality(mesh.points, mesh.cells).max() < 2


def test_mesh_from_mask_3d():
    i, j, k = np.mgrid[0:16, 0:16, 0:16]
    mask = ((i - 7.5) ** 2 + (j - 7.5) ** 2 + (k - 7.5) ** 2 < 36).astype(np.uint8)
    mesh, report = ventrack.mesh_from_mask(mask, spacing=1.0, size=2.0)
    assert mesh.dim == 3 and mesh.cells.shape[1] == 4
    assert report["all_prescribed"] == 0
    assert ventrack.quality_stats(mesh.points, mesh.cells)["inverted"] == 0


def test_chan_vese_two_regions():
    img = np.zeros((40, 50))
    img[10:30, 15:35] = 1.0
    img += 0.05 * np.random.default_rng(0).standard_normal(img.shape)
    seg, phi, info = ventrack.chan_vese(img, extended_output=True)
    assert seg.shape == img.shape and seg.dtype == bool
    inside = seg[20, 25]
    assert (seg[10:30, 15:35] == inside).mean() > 0.95
    assert (seg[:5, :] != inside).mean() > 0.95
    assert info["iterations"] >= 1 and phi.shape == img.shape


def test_chan_vese_like_scikit_image():
    skimage = pytest.importorskip("skimage.segmentation")
    img = np.zeros((30, 30))
    img[8:22, 5:20] = 1.0
    ours = ventrack.chan_vese(img, max_num_iter=200)
    theirs = skimage.chan_vese(img, max_num_iter=200)
    assert (ours == theirs).mean() > 0.99


def test_meshio_round_trip():
    pytest.importorskip("meshio")
    mesh, _ = ventrack.triangulate([circle(30, 1.0)])
    m = ventrack.to_meshio(mesh)
    back = ventrack.from_meshio(m)
    assert np.array_equal(back.points, mesh.points)
    assert np.array_equal(back.cells, mesh.cells)
    assert np.array_equal(back.boundary_id, mesh.boundary_id)


def test_pyvista_round_trip():
    pytest.importorskip("pyvista")
    i, j, k = np.mgrid[0:12, 0:12, 0:12]
    mask = ((i - 5.5) ** 2 + (j - 5.5) ** 2 + (k - 5.5) ** 2 < 20).astype(float)
    mesh, _ = ventrack.mesh_from_mask(mask, size=2.0)
    grid = ventrack.to_pyvista(mesh)
    assert grid.n_cells == len(mesh.cells)
    back = ventrack.from_pyvista(grid)
    assert np.array_equal(back.points, mesh.points)
    assert np.array_equal(back.cells, mesh.cells)
    vol = grid.volume
    q = ventrack.quality(back.points, back.cells)
    assert vol > 0 and len(q) == grid.n_cells


def test_outputs_are_writable_numpy_arrays():
    mesh, _ = ventrack.triangulate([circle(20, 1.0)])
    mesh.points[0, 0] += 1.0
    q = ventrack.quality(mesh.points, mesh.cells)
    q[:] = 0
    assert q.sum() == 0
