#!/usr/bin/python3
"""Writes inactive.vdb and inactive.raw beside this script (Debian's python3-openvdb, OpenVDB
10): a float grid `density` (background 0) whose active box holds inactive values other than
the background: a ball of active voxels, inactive voxels of value 0.3 set one by one inside
its box (leaf voxels that are off), and an inactive 8^3 tile of value 0.6 (a tile of an
internal node) at a corner of the box. inactive.raw is OpenVDB's own dense copy (getValue over
the active bounding box, float32, x fastest), which the reader must match. Kept apart from the
other scripts so that the files they wrote stay byte for byte as committed."""
import numpy as np
import pyopenvdb as vdb
import os

from dense_copy import dense_copy

here = os.path.dirname(os.path.abspath(__file__))
g = vdb.FloatGrid(0.0)
g.name = "density"
acc = g.getAccessor()
n = 20
c = (n - 1) / 2.0
for k in range(n):
    for j in range(n):
        for i in range(n):
            r = np.sqrt((i - c) ** 2 + (j - c) ** 2 + (k - c) ** 2) / (n / 2.0)
            if r < 1.0:
                acc.setValueOn((i, j, k), float(1.0 - r))
            elif (i + 2 * j + 3 * k) % 5 == 0 and k < 16:
                acc.setValueOff((i, j, k), 0.3)
# An inactive tile: the 8^3 block at (16..23)^3 cleared to a constant, off.
g.fill((16, 16, 16), (23, 23, 23), 0.6, active=False)
g.transform = vdb.createLinearTransform(voxelSize=0.1)
vdb.write(os.path.join(here, "inactive.vdb"), grids=[g])

dims, lo, dense = dense_copy(g, os.path.join(here, "inactive.raw"))
print(f"dims {dims} first voxel {lo}; values: 0.3 x {int((dense == 0.3).sum())}, "
      f"0.6 x {int((dense == np.float32(0.6)).sum())}, active leaves {g.leafCount()}")
