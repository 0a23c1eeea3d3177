"""Shared fixtures: the command-line binary (VENTRACK, or target/release/ventrack) and the shipped
meshes read with meshio."""

import os
import pathlib
import subprocess

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
DATA = ROOT / "data"
MESHES = DATA / "meshes"


@pytest.fixture(scope="session")
def cli():
    exe = os.environ.get("VENTRACK", str(ROOT / "target" / "release" / "ventrack"))
    if not os.path.exists(exe):
        pytest.skip(f"the ventrack binary is not built ({exe})")

    def run(*args, check=True):
        r = subprocess.run([exe, *map(str, args)], capture_output=True, text=True)
        if check and r.returncode != 0:
            raise AssertionError(f"ventrack {' '.join(map(str, args))}: exit {r.returncode}\n{r.stderr}")
        return r

    return run


def read(path):
    """(points (n, D), cells, fixed flags or None) of a mesh file, with meshio."""
    import meshio

    m = meshio.read(path) if not str(path).endswith(".vtk.gz") else read_gz(path)
    kinds = {b.type for b in m.cells}
    if "tetra" in kinds:
        cells, d = m.get_cells_type("tetra"), 3
    else:
        cells, d = m.get_cells_type("triangle"), 2
    pts = np.asarray(m.points, dtype=np.float64)[:, :d].copy()
    fixed = m.point_data.get("fixed")
    return pts, np.asarray(cells), None if fixed is None else np.asarray(fixed).ravel(), m


def read_gz(path):
    import gzip
    import tempfile

    import meshio

    with tempfile.NamedTemporaryFile(suffix=".vtk") as f:
        f.write(gzip.decompress(pathlib.Path(path).read_bytes()))
        f.flush()
        return meshio.read(f.name)


@pytest.fixture(scope="session")
def annulus():
    return read(MESHES / "annulus2d_perturbed.vtk.gz")


@pytest.fixture(scope="session")
def annulus_unperturbed():
    return read(MESHES / "annulus2d_unperturbed.vtk.gz")


@pytest.fixture(scope="session")
def cube():
    return read(MESHES / "cube_cavity3d_perturbed.vtk.gz")
