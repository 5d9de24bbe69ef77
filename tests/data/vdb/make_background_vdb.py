#!/usr/bin/python3
"""Writes background.vdb and background.raw beside this script (Debian's python3-openvdb,
OpenVDB 10): a float grid `density` whose background value is 0.25, with a ball of active
voxels (values 1 - r, in (0, 1]) set one by one, so the voxels of its bounding box outside the
ball are inactive and hold the background. background.raw is OpenVDB's own dense copy over the
active bounding box (float32, x fastest; dims and first voxel in the test), which the reader
must match: inactive voxels read as the background, not 0. Also roottile.vdb: an active
root-level tile (a constant 4096^3 block, OpenVDB's coarsest) beside one voxel, which must
count in the grid's extent rather than vanish. Kept apart from make_vdb.py so that the files
it wrote stay byte for byte as committed."""
import numpy as np
import pyopenvdb as vdb
import os

from dense_copy import dense_copy

here = os.path.dirname(os.path.abspath(__file__))
g = vdb.FloatGrid(0.25)
g.name = "density"
acc = g.getAccessor()
n = 12
c = (n - 1) / 2.0
for k in range(n):
    for j in range(n):
        for i in range(n):
            r = np.sqrt((i - c) ** 2 + (j - c) ** 2 + (k - c) ** 2) / (n / 2.0)
            if r < 1.0:
                acc.setValueOn((i - 2, j + 1, k + 4), float(1.0 - r))
g.transform = vdb.createLinearTransform(voxelSize=0.1)
vdb.write(os.path.join(here, "background.vdb"), grids=[g])

dims, lo, dense = dense_copy(g, os.path.join(here, "background.raw"))
print(f"dims {dims} first voxel {lo} background {g.background}")

t = vdb.FloatGrid(0.0)
t.name = "density"
t.fill((0, 0, 0), (4095, 4095, 4095), 0.5, active=True)
t.getAccessor().setValueOn((5000, 0, 0), 1.0)
vdb.write(os.path.join(here, "roottile.vdb"), grids=[t])
