#!/usr/bin/env python3
"""Writes the NIfTI-1 test files beside this script with nibabel (pip install nibabel numpy):
a 5 x 3 x 2 int16 grid with values 100 * x + 10 * y + z - 50, spacing (0.5, 0.75, 2.0) and the
first voxel's centre at (10, -20, 30), stored as

- grid_sform.nii: little-endian, the affine as the sform (qform unset), value scaling 2x + 1;
- grid_qform.nii.gz: gzip, the affine as a qform with the x axis running backwards
  (the first stored voxel at the highest x);
- grid_big.nii: big-endian;
- rotated.nii: the grid turned 30 degrees about z (resampled on load);
- series.nii: a 4D image of two time points (refused: one volume at a time).
Run it again only to change the files; the tests read the committed copies."""
import os
import numpy as np
import nibabel as nib

here = os.path.dirname(os.path.abspath(__file__))
x, y, z = np.meshgrid(np.arange(5), np.arange(3), np.arange(2), indexing="ij")
data = (100 * x + 10 * y + z - 50).astype(np.int16)
affine = np.diag([0.5, 0.75, 2.0, 1.0])
affine[:3, 3] = [10.0, -20.0, 30.0]

img = nib.Nifti1Image(data, affine)
img.header.set_sform(affine, code=1)
img.header.set_qform(None, code=0)
img.header.set_slope_inter(2.0, 1.0)
nib.save(img, os.path.join(here, "grid_sform.nii"))

# x backwards: stored voxel i sits at world x = 12 - 0.5 i (the same world grid).
flipped = affine.copy()
flipped[0, 0] = -0.5
flipped[0, 3] = 12.0
q = nib.Nifti1Image(data[::-1, :, :].copy(), flipped)
q.header.set_qform(flipped, code=1)
q.header.set_sform(None, code=0)
nib.save(q, os.path.join(here, "grid_qform.nii.gz"))

hdr = nib.Nifti1Header(endianness=">")
hdr.set_data_dtype(">i2")
big = nib.Nifti1Image(data.astype(">i2"), affine, header=hdr)
big.header.set_sform(affine, code=1)
nib.save(big, os.path.join(here, "grid_big.nii"))

c, s = np.cos(np.radians(30)), np.sin(np.radians(30))
rot = affine.copy()
rot[:3, :3] = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]) @ np.diag([0.5, 0.75, 2.0])
nib.save(nib.Nifti1Image(data, rot), os.path.join(here, "rotated.nii"))

nib.save(nib.Nifti1Image(np.stack([data, data], axis=3), affine), os.path.join(here, "series.nii"))
