"""track (in memory) and run (a scenario file) against `ventrack run` on the phantom slice."""

import json

import numpy as np
import pytest

import ventrack
from conftest import DATA

SIM1 = DATA / "scenarios" / "phantom2d_sim1.toml"


def png(name):
    from PIL import Image

    # ventrack reads a PNG with i along a row (x) and j down the columns (y).
    return np.asarray(Image.open(DATA / "phantom2d" / name), dtype=np.float32).T


def screen(image):
    """A PNG's rows run down the screen: ventrack's reader puts y up (origin at the bottom row)."""
    return dict(origin=(0.0, image.shape[1] - 1.0), direction=[[1.0, 0.0], [0.0, -1.0]])


def scans():
    return [
        dict(image=png(f"image_t{t}.png"), time=time, **screen(png(f"image_t{t}.png")), filter=3, threshold=120, keep=2,
             brain_threshold=30, truth=png(f"ventricles_t{t}.png"), name=f"image_t{t}.png")
        for t, time in ((1, 3.0), (2, 6.0))
    ]


CONFIG = {
    "boundary": {"method": "traced", "track_brain": False},
    "mesh": {"min_angle": 30, "grade": 0.3},
    "warp": {"schedule": "one-step"},
    "improve": {"method": "all"},
}


@pytest.fixture(scope="module")
def cli_run(cli, tmp_path_factory):
    out = tmp_path_factory.mktemp("sim1")
    cli("run", SIM1, "--out", out, "--force", "--quiet")
    return out


def test_track_matches_cli_run(cli_run):
    r = ventrack.track(scans(), CONFIG)
    ref = json.loads((cli_run / "quality.json").read_text())
    rec = r["record"]
    assert len(rec["times"]) == len(ref["times"]) == 2
    for mine, theirs in zip(rec["times"], ref["times"]):
        for k in ("time", "threshold", "ventricles_segmented", "ventricles_level_set",
                  "mesh_measure", "steps", "quality", "truth"):
            assert mine[k] == theirs[k], k
    assert len(rec["steps"]) == len(ref["steps"])
    assert len(r["meshes"]) == 2 and len(r["boundaries"]) == 2
    m0, m1 = r["meshes"]
    assert np.array_equal(m0.cells, m1.cells)
    assert len(r["steps"]) == len(rec["steps"])
    assert r["notes"]


def test_run_scenario(cli_run, tmp_path):
    s = ventrack.run(SIM1, out=tmp_path / "sim1")
    assert s["dim"] == 2 and s["steps"] >= 1
    ref = json.loads((cli_run / "quality.json").read_text())
    mine = json.loads((tmp_path / "sim1" / "quality.json").read_text())
    assert mine["times"] == ref["times"] or [t["quality"] for t in mine["times"]] == [
        t["quality"] for t in ref["times"]]
    with pytest.raises(ValueError, match="force"):
        ventrack.run(SIM1, out=tmp_path / "sim1")
    ventrack.run(SIM1, out=tmp_path / "sim1", force=True)


def test_track_accepts_objects():
    class Scan:
        def __init__(self, d):
            self.__dict__.update(d)

    r = ventrack.track([Scan(s) for s in scans()], CONFIG)
    assert len(r["meshes"]) == 2
