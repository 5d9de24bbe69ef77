"""OpenVDB's own dense copy of a grid for the test files (make_vdb.py,
make_background_vdb.py, make_inactive_vdb.py): getValue over the active bounding box,
active or not."""
import numpy as np


def dense_copy(grid, path):
    """Writes `grid`'s values over its active bounding box to `path` as float32, x fastest;
    returns the box's dims, its first voxel and the values (z, y, x)."""
    lo, hi = grid.evalActiveVoxelBoundingBox()
    dims = [hi[i] - lo[i] + 1 for i in range(3)]
    dense = np.zeros((dims[2], dims[1], dims[0]), dtype=np.float32)
    ca = grid.getConstAccessor()
    for k in range(dims[2]):
        for j in range(dims[1]):
            for i in range(dims[0]):
                dense[k, j, i] = ca.getValue((lo[0] + i, lo[1] + j, lo[2] + k))
    dense.astype("<f4").tofile(path)
    return dims, lo, dense
