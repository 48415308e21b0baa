# A pickle-free regen_bench archive (.npz), e.g. written by `regen-data convert`.
name: archive
loader: archive
target_fps: 5.0
path: ???
observed_dofs: null     # DOF names or indices to keep, e.g. [RightHand_x, RightHand_y, RightHand_z]
controlled_dofs: null
