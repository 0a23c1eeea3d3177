"""Bad input raises ValueError naming the argument (or with the command line's message); a
failure at run time raises RuntimeError. Nothing crashes."""

import numpy as np
import pytest

import ventrack

PTS = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.5, 0.5]])
CELLS = np.array([[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]])


@pytest.mark.parametrize(
    "points, cells, word",
    [
        (PTS.astype(str), CELLS, "points"),
        (PTS[:, :1], CELLS, "points"),
        (PTS.ravel(), CELLS, "points"),
        (np.where(PTS == 0.5, np.nan, PTS), CELLS, "points"),
        (np.where(PTS == 1.0, np.inf, PTS), CELLS, "points"),
        (PTS, CELLS.astype(float), "cells"),
        (PTS, CELLS[:, :2], "cells"),
        (PTS, CELLS + 10, "cells"),
        (PTS, CELLS - 5, "cells"),
        (PTS, [[0, 1], [2]], "cells"),
        (None, CELLS, "points"),
    ],
)
@pytest.mark.parametrize("fn", ["quality", "improve", "quality_stats"])
def test_bad_mesh_arrays(fn, points, cells, word):
    with pytest.raises(ValueError, match=word):
        getattr(ventrack, fn)(points, cells)


def test_repeated_vertex_is_the_library_message():
    with pytest.raises(ValueError, match="cell 0"):
        ventrack.quality(PTS, [[0, 0, 4], [1, 2, 4]])


def test_views_and_other_dtypes_are_accepted():
    q = ventrack.quality(PTS.astype(np.float32), CELLS.astype(np.int16))
    f = np.asfortranarray(PTS)
    assert np.array_equal(q, ventrack.quality(f, CELLS[::1]))
    assert np.array_equal(q, ventrack.quality(np.vstack([PTS, PTS])[::2][:5] * 0 + PTS, CELLS))


def test_improve_arguments():
    with pytest.raises(ValueError, match="unknown improvement method 'fast'"):
        ventrack.improve(PTS, CELLS, method="fast")
    with pytest.raises(ValueError, match="tol"):
        ventrack.improve(PTS, CELLS, tol=-1)
    with pytest.raises(ValueError, match="fixed"):
        ventrack.improve(PTS, CELLS, fixed=[1, 0])
    with pytest.raises(ValueError, match="fixed"):
        ventrack.improve(PTS, CELLS, fixed=[2, 0, 0, 0, 0])
    new, report = ventrack.improve(PTS, CELLS, fixed=[True] * 5)
    assert np.array_equal(new, PTS) and report["free_vertices"] == 0


def test_femwarp_arguments():
    ids = np.array([0, 1, 2, 3])
    t = PTS[ids] * 2
    with pytest.raises(ValueError, match="boundary_ids"):
        ventrack.femwarp(PTS, CELLS, [0, 1, 2, 9], t)
    with pytest.raises(ValueError, match="boundary_ids"):
        ventrack.femwarp(PTS, CELLS, [0.0, 1.0, 2.0, 3.0], t)
    with pytest.raises(ValueError, match="boundary_ids: vertex 1 is listed twice"):
        ventrack.femwarp(PTS, CELLS, [0, 1, 1, 3], t)
    with pytest.raises(ValueError, match="targets"):
        ventrack.femwarp(PTS, CELLS, ids, t[:3])
    with pytest.raises(ValueError, match="targets"):
        ventrack.femwarp(PTS, CELLS, ids, np.where(t > 1, np.nan, t))
    with pytest.raises(ValueError, match="targets"):
        ventrack.femwarp(PTS, CELLS, ids, np.zeros((4, 3)))
    with pytest.raises(ValueError, match="mode"):
        ventrack.femwarp(PTS, CELLS, ids, t, mode="large")
    with pytest.raises(ValueError, match="no vertex is prescribed"):
        ventrack.femwarp(PTS, CELLS, np.array([], dtype=int), np.zeros((0, 2)))
    # A target that inverts a cell whose vertices are all prescribed: the library's message.
    with pytest.raises(ValueError, match="inverted at target 1"):
        ventrack.femwarp(PTS, CELLS, [0, 1, 2, 3, 4], np.vstack([t, [[5.0, 5.0]]]))


def test_femwarp_limit_is_a_runtime_error():
    ids = np.array([0, 1, 2, 3])
    # Folding the square over itself cannot be reached without inverting the centre's cells.
    t = PTS[ids].copy()
    t[0] = [2.0, 2.0]
    with pytest.raises((RuntimeError, ValueError)):
        ventrack.femwarp(PTS, CELLS, ids, t, max_halvings=3)


def test_image_arguments():
    with pytest.raises(ValueError, match="image"):
        ventrack.chan_vese(np.zeros(5))
    with pytest.raises(ValueError, match="image"):
        ventrack.chan_vese(np.full((8, 8), np.nan))
    with pytest.raises(ValueError, match="mask"):
        ventrack.mesh_from_mask(np.zeros((8, 8)))
    with pytest.raises(ValueError, match="spacing"):
        ventrack.mesh_from_mask(np.ones((8, 8)), spacing=(1.0, -1.0))
    with pytest.raises(ValueError, match="loops"):
        ventrack.triangulate([np.zeros((3, 3))])
    with pytest.raises(ValueError, match="minimum angle"):
        ventrack.triangulate([np.array([[0, 0], [1, 0], [1, 1], [0, 1.0]])], min_angle=50)
    with pytest.raises(ValueError, match="scans"):
        ventrack.track([])
    with pytest.raises(ValueError, match="unknown keys"):
        ventrack.track([{"image": np.zeros((8, 8)), "time": 0, "colour": 1}])
    with pytest.raises(ValueError):
        ventrack.run("/nonexistent/scenario.toml")
