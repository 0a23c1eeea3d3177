"""Cross-check ventrack's image stage against scipy / scikit-image / nibabel.

  mean filter   vs scipy.ndimage.uniform_filter (mode="reflect"), k = 1..7 (even k too), 2D and 3D
  median filter vs scipy.ndimage.median_filter (mode="reflect"), k = 3, 4
  Otsu          vs skimage.filters.threshold_otsu (float image)
  NIfTI         an oblique int16 file with scl_slope/inter: values and affine survive a
                read + write through ventrack (compared with nibabel)

Run: python scripts/crosscheck_image.py [--ventrack target/debug/ventrack]
Exits non-zero on any failure and prints a summary table.
"""

import argparse
import os
import re
import subprocess
import sys
import tempfile

import nibabel as nib
import numpy as np
from scipy import ndimage
from skimage.filters import threshold_otsu


def find_binary(given):
    if given:
        return given
    if os.environ.get("VENTRACK_BIN"):
        return os.environ["VENTRACK_BIN"]
    found = [p for p in ("target/release/ventrack", "target/debug/ventrack") if os.path.exists(p)]
    if found:
        return max(found, key=os.path.getmtime)  # the most recent build
    sys.exit("ventrack binary not found: build it or pass --ventrack")


def run(binary, *args):
    r = subprocess.run([binary, *map(str, args)], capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"ventrack {' '.join(map(str, args))}: {r.stderr.strip()}")
    return r.stdout


def save(path, data, affine=None):
    img = nib.Nifti1Image(data, np.eye(4) if affine is None else affine)
    nib.save(img, path)


def load(path):
    return np.asarray(nib.load(path).dataobj, dtype=np.float64)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--ventrack")
    a = ap.parse_args()
    binary = find_binary(a.ventrack)
    rng = np.random.default_rng(5)
    rows = []  # (check, case, error, tolerance)
    with tempfile.TemporaryDirectory() as d:
        for shape in [(61, 47), (33, 29, 21)]:
            vol = (rng.random(shape) * 1000).astype(np.float32)
            src = os.path.join(d, "in.nii")
            save(src, vol)
            for k in [1, 2, 3, 4, 6, 7]:
                out = os.path.join(d, "mean.nii")
                run(binary, "filter", src, "--mean", k, "--out", out, "--force")
                ours = load(out)
                ref = ndimage.uniform_filter(vol.astype(np.float64), size=k, mode="reflect")
                rows.append(("mean", f"{shape} k={k}", np.abs(ours - ref).max(), 1e-3))
            for k in [3, 4]:
                out = os.path.join(d, "median.nii")
                run(binary, "filter", src, "--median", k, "--out", out, "--force")
                ours = load(out)
                ref = ndimage.median_filter(vol, size=k, mode="reflect")
                rows.append(("median", f"{shape} k={k}", np.abs(ours - ref).max(), 1e-6))

        # Otsu on a noisy bright ball (an inner component, so segment accepts it).
        z, y, x = np.mgrid[0:30, 0:32, 0:34]
        ball = ((x - 17) ** 2 + (y - 16) ** 2 + (z - 15) ** 2 < 64).astype(np.float64)
        img = (ball * 120 + 30 + rng.normal(0, 12, ball.shape)).astype(np.float32)
        src = os.path.join(d, "ball.nii")
        save(src, img.transpose(2, 1, 0))  # NIfTI i fastest = x
        outp = run(binary, "segment", src, "--otsu", "--above", "--out", os.path.join(d, "m.nii"))
        t = float(re.search(r"threshold ([-0-9.eE+]+)", outp).group(1))
        ref = threshold_otsu(img)
        rows.append(("otsu", "noisy ball 34x32x30", abs(t - ref), 1e-3 * float(np.ptp(img))))

        # NIfTI geometry and scaling.
        raw = rng.integers(-300, 300, size=(9, 8, 7)).astype(np.int16)
        th = 0.4
        rot = np.array([[np.cos(th), -np.sin(th), 0], [np.sin(th), np.cos(th), 0], [0, 0, 1]])
        aff = np.eye(4)
        aff[:3, :3] = rot @ np.diag([0.8, 1.2, 2.5])
        aff[:3, 3] = [-20, 14, 33]
        im = nib.Nifti1Image(raw, aff)
        im.header.set_slope_inter(0.5, 10.0)
        src = os.path.join(d, "obl.nii.gz")
        nib.save(im, src)
        out = os.path.join(d, "obl_out.nii.gz")
        run(binary, "filter", src, "--mean", 1, "--out", out, "--force")
        back = nib.load(out)
        rows.append(("nifti", "scaled values", np.abs(load(out) - (raw * 0.5 + 10.0)).max(), 1e-4))
        rows.append(("nifti", "oblique affine", np.abs(back.affine - aff).max(), 1e-4))

    ok = True
    print(f"{'check':8} {'case':26} {'max error':>12} {'tolerance':>10}  result")
    for check, case, err, tol in rows:
        good = bool(err <= tol)
        ok &= good
        print(f"{check:8} {case:26} {err:12.3g} {tol:10.3g}  {'ok' if good else 'FAIL'}")
    print("all ok" if ok else "FAILED")
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
