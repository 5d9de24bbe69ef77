#!/usr/bin/python3
"""Writes the OpenVDB test files beside this script (Debian's python3-openvdb, OpenVDB 10):

- cloud.vdb: a float grid `density`: a soft ball of leaf voxels (values in (0, 1]) and one
  constant 8^3 tile (a leaf-level tile, value 0.5), voxel size 0.05, translated;
- cloud.raw: the same densities as a dense float32 grid (x fastest) over the grid's active
  bounding box, with cloud.txt giving its dims and origin, and cloud.nhdr a NRRD header for
  it: the tests read both and compare;
- half.vdb: the same grid saved as half floats;
- two_grids.vdb: two float grids, neither named `density`;
- vector.vdb: a Vec3 grid only.
cloud_zip.vdb and cloud_none.vdb are cloud.vdb rewritten with zip and with no compression by
recompress_vdb.py (python3-openvdb writes blosc only).
Run it again only to change the files; the tests read the committed copies."""
import numpy as np
import pyopenvdb as vdb
import os

from dense_copy import dense_copy

here = os.path.dirname(os.path.abspath(__file__))
n = 20
z, y, x = np.mgrid[0:n, 0:n, 0:n].astype(np.float64)
c = (n - 1) / 2.0
r = np.sqrt((x - c) ** 2 + (y - c) ** 2 + (z - c) ** 2) / (n / 2.0)
ball = np.clip(1.0 - r, 0.0, 1.0).astype(np.float32)  # indexed [z, y, x]

def cloud():
    g = vdb.FloatGrid(0.0)
    g.name = "density"
    # copyFromArray takes [x, y, z] indexing; the ball starts at index (3, -2, 5).
    g.copyFromArray(np.ascontiguousarray(ball.transpose(2, 1, 0)), ijk=(3, -2, 5), tolerance=0.0)
    # A constant tile of 8^3 voxels at an 8-aligned corner beside the ball.
    g.fill((24, 0, 8), (31, 7, 15), 0.5, active=True)
    g.transform = vdb.createLinearTransform(voxelSize=0.05)
    g.transform.translate((0.25, -0.5, 1.0))
    return g

g = cloud()
vdb.write(os.path.join(here, "cloud.vdb"), grids=[g])
h = cloud()
h.saveFloatAsHalf = True
vdb.write(os.path.join(here, "half.vdb"), grids=[h])

# The dense copy over the active box.
dims, lo, dense = dense_copy(g, os.path.join(here, "cloud.raw"))
origin = [0.25 + 0.05 * lo[0], -0.5 + 0.05 * lo[1], 1.0 + 0.05 * lo[2]]
with open(os.path.join(here, "cloud.txt"), "w") as f:
    f.write(f"dims {dims[0]} {dims[1]} {dims[2]}\norigin {origin[0]} {origin[1]} {origin[2]}\n")
with open(os.path.join(here, "cloud.nhdr"), "w") as f:
    f.write("NRRD0004\ntype: float\ndimension: 3\n"
            f"sizes: {dims[0]} {dims[1]} {dims[2]}\nendian: little\nencoding: raw\n"
            f"space dimension: 3\nspace directions: (0.05,0,0) (0,0.05,0) (0,0,0.05)\n"
            f"space origin: ({origin[0]},{origin[1]},{origin[2]})\ndata file: cloud.raw\n")

a = cloud(); a.name = "smoke"
b = cloud(); b.name = "temperature"
vdb.write(os.path.join(here, "two_grids.vdb"), grids=[a, b])
v = vdb.Vec3SGrid()
v.name = "velocity"
v.fill((0, 0, 0), (7, 7, 7), (1.0, 0.0, 0.0), active=True)
vdb.write(os.path.join(here, "vector.vdb"), grids=[v])
