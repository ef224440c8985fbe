"""NumPy poses and trajectory files: one of each (no JAX; evaluation and the loaders share them).

    se3.py        from_rt, inverse, nearest_rigid, chain_relative, relative_poses, rotation_angle,
                  quat_to_matrix / matrix_to_quat (TUM's xyzw), slerp, interpolate
    files.py      KITTI 12-column and TUM 8-column trajectory files: read, detect, write,
                  TrajectoryWriter (line-buffered, for runs that may crash)
    associate.py  TUM's one-to-one greedy stamp association
"""
