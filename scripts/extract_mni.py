"""Extract the demo inputs in data/ from the MNI ICBM152 2009a T1 template shipped in nilearn.

Writes
  data/mni_axial_ventricles.png   one axial slice (1 mm, 8-bit) through the lateral ventricles
  data/mni_ventricles_crop.nii.gz a 2 mm crop around the ventricles (uint8, with its affine)
and, with --slices, per world z (mm) of the list:
  data/mni_axial_z{z}.png              the axial slice at z (same layout as the first)
  data/mni_axial_z{z}_ventricles.png   its base ventricle mask (0/255), see ventricle_mask()
and, with --crop-mask, data/mni_ventricles_crop_ventricles.nii.gz, the crop's base ventricle
mask (uint8 0/1, the crop's affine).

PNG layout: column = NIfTI i (world x, subject's right to the right), row 0 = the most anterior
voxel row, so that ventrack's PNG convention (rows downward, world y upward) puts anterior up.
Run: python scripts/extract_mni.py [--out data] [--slices 10,14,18,24] [--crop-mask]
"""

import argparse
import os
import sys

import nibabel as nib
import numpy as np
from PIL import Image  # noqa: F401  (pillow comes with scikit-image)
from scipy import ndimage as ndi

# The base ventricle mask: the template's CSF level is about 55-75, white matter about 210.
CSF_BELOW = 120  # voxels at or below are CSF (the threshold of the shipped 2D demo's mask)
BRAIN_ABOVE = 30  # the brain: above this, holes filled
MIN_VOXELS = 20  # smaller dark components are sulci or noise
# The lateral ventricles lie in this world box (mm): a dark component that leaves it is a
# sulcus, the interhemispheric fissure or a cistern, not a ventricle.
BOX_X = (-30.0, 30.0)
BOX_Y = (-62.0, 34.0)
# Behind this y (mm), a component centred within MIDLINE mm of x = 0 is the cisterns around the
# pineal region or the third ventricle's posterior recess, not a lateral ventricle.
MIDLINE = 5.0
POSTERIOR_Y = -10.0
# In 3D the lateral ventricles reach the third ventricle through the foramina of Monro; the
# voxels within this distance (mm) of the midline plane are cut so that each lateral ventricle
# is its own part; the atria reach further out than in the slices (box x widened to this), and
# the two largest parts are kept (the lateral ventricles; the rest are the cisterns below).
MIDLINE_CUT_3D = 2.0
BOX_X_3D = (-36.0, 36.0)


def template_path():
    import nilearn

    p = os.path.join(
        os.path.dirname(nilearn.__file__),
        "datasets",
        "data",
        "mni_icbm152_t1_tal_nlin_sym_09a_converted.nii.gz",
    )
    if not os.path.exists(p):
        sys.exit(f"template not found: {p}")
    return p


def ventricle_mask(vol, world):
    """The base ventricle mask of a slice (2D array) or volume (3D), `world(index_array)` giving
    the world x, y (mm) of voxel indices. Steps: CSF = at or below CSF_BELOW inside the brain;
    in 3D the midline slab is cut; connected parts (face neighbours) of at least MIN_VOXELS;
    kept when every voxel lies in the box BOX_X x BOX_Y and the part is not a midline posterior
    one; in 3D the box is BOX_X_3D x BOX_Y and only the two largest such parts are kept.
    Returns a bool array."""
    brain = ndi.binary_fill_holes(vol > BRAIN_ABOVE)
    csf = (vol <= CSF_BELOW) & brain
    idx = np.indices(vol.shape)
    x, y = world(idx)
    box_x = BOX_X
    if vol.ndim == 3:
        csf &= np.abs(x) > MIDLINE_CUT_3D
        box_x = BOX_X_3D
    lab, n = ndi.label(csf)
    parts = []
    for c in range(1, n + 1):
        part = lab == c
        if part.sum() < MIN_VOXELS:
            continue
        px, py = x[part], y[part]
        inside = px.min() >= box_x[0] and px.max() <= box_x[1]
        inside &= py.min() >= BOX_Y[0] and py.max() <= BOX_Y[1]
        midline = abs(px.mean()) < MIDLINE and py.mean() < POSTERIOR_Y
        if inside and not midline:
            parts.append(part)
    if vol.ndim == 3:
        parts = sorted(parts, key=lambda p: -int(p.sum()))[:2]
    keep = np.zeros(vol.shape, bool)
    for part in parts:
        keep |= part
    return keep


def axial_slice(d, aff, z):
    """The axial slice at world z (mm), its voxel k and the world x, y of its (i, j) indices."""
    inv = np.linalg.inv(aff)
    k = int(round((inv @ [0, 0, z, 1])[2]))

    def world(idx):
        i, j = idx
        return aff[0, 0] * i + aff[0, 3], aff[1, 1] * j + aff[1, 3]

    return d[:, :, k], k, world


def to_png(sl):
    """(i, j) array to the PNG layout: rows from the most anterior j down, columns = i."""
    return np.ascontiguousarray(sl.T[::-1, :])


def write_slices(d, aff, out, zs):
    for z in zs:
        sl, k, world = axial_slice(d, aff, z)
        m = ventricle_mask(sl.astype(np.float64), world)
        tag = f"{z:g}".replace("-", "m")
        Image.fromarray(to_png(sl), mode="L").save(
            os.path.join(out, f"mni_axial_z{tag}.png"), optimize=True
        )
        Image.fromarray(to_png((m * 255).astype(np.uint8)), mode="L").save(
            os.path.join(out, f"mni_axial_z{tag}_ventricles.png"), optimize=True
        )
        sizes = sorted(np.bincount(ndi.label(m)[0].ravel())[1:].tolist(), reverse=True)
        print(f"mni_axial_z{tag}.png  z = {z} mm (k = {k}); ventricle parts (pixels): {sizes}")


def write_crop(d, aff, out, with_mask):
    # 2 mm crop: average 2x2x2 blocks inside a box around the lateral ventricles (world mm).
    inv = np.linalg.inv(aff)
    lo = np.array([-40.0, -64.0, -10.0])
    hi = np.array([40.0, 40.0, 40.0])
    ilo = np.floor((inv @ np.append(lo, 1))[:3]).astype(int)
    ihi = np.ceil((inv @ np.append(hi, 1))[:3]).astype(int)
    n = (ihi - ilo) // 2
    box = d[ilo[0] : ilo[0] + 2 * n[0], ilo[1] : ilo[1] + 2 * n[1], ilo[2] : ilo[2] + 2 * n[2]]
    box = box.astype(np.float64).reshape(n[0], 2, n[1], 2, n[2], 2).mean(axis=(1, 3, 5))
    crop = np.round(box).astype(np.uint8)
    caff = aff.copy()
    caff[:3, :3] = aff[:3, :3] * 2.0
    # Centre of the first 2x2x2 block.
    caff[:3, 3] = (aff @ np.append(ilo + 0.5, 1))[:3]

    def save(data, name):
        img = nib.Nifti1Image(data, caff)
        img.set_sform(caff, code=2)
        img.set_qform(caff, code=2)
        nib.save(img, os.path.join(out, name))

    save(crop, "mni_ventricles_crop.nii.gz")
    print(f"mni_ventricles_crop.nii.gz  {crop.shape}, 2 mm, {lo} .. {hi} mm")
    if with_mask:

        def world(idx):
            i, j, _ = idx
            return caff[0, 0] * i + caff[0, 3], caff[1, 1] * j + caff[1, 3]

        m = ventricle_mask(crop.astype(np.float64), world)
        save(m.astype(np.uint8), "mni_ventricles_crop_ventricles.nii.gz")
        sizes = sorted(np.bincount(ndi.label(m)[0].ravel())[1:].tolist(), reverse=True)
        print(f"mni_ventricles_crop_ventricles.nii.gz  ventricle parts (voxels): {sizes}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="data")
    ap.add_argument("--z", type=float, default=18.0, help="world z (mm) of the axial slice")
    ap.add_argument(
        "--slices",
        default="",
        help="comma-separated world z (mm) of more slices, each with its base ventricle mask",
    )
    ap.add_argument(
        "--crop-mask", action="store_true", help="also write the crop's base ventricle mask"
    )
    a = ap.parse_args()
    img = nib.load(template_path())
    d = np.asarray(img.dataobj).astype(np.uint8)
    aff = img.affine
    os.makedirs(a.out, exist_ok=True)
    sl, k, _ = axial_slice(d, aff, a.z)
    png = to_png(sl)
    Image.fromarray(png, mode="L").save(
        os.path.join(a.out, "mni_axial_ventricles.png"), optimize=True
    )
    print(f"mni_axial_ventricles.png  {png.shape[1]}x{png.shape[0]}, 1 mm, z = {a.z} mm (k = {k})")
    write_crop(d, aff, a.out, a.crop_mask)
    zs = [float(z) for z in a.slices.split(",") if z.strip()]
    write_slices(d, aff, a.out, zs)


if __name__ == "__main__":
    main()
