# The public Buetepage et al. human-human CSVs (hh/p1, hh/p2, hh/segmentation).
name: buetepage
loader: buetepage
target_fps: 5.0
root: ???
observed_dofs: null     # DOF names or indices to keep, e.g. [RightHand_x, RightHand_y, RightHand_z]
controlled_dofs: null
