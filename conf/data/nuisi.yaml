# NuiSI human-human recordings, preprocessed (../shared/data/nuisi). Legacy
# pickled object arrays: loading needs an explicit allow_pickle: true.
name: nuisi
loader: nuisi
target_fps: 5.0
path: ../shared/data/nuisi/traj_data.npz
allow_pickle: true
observed_dofs: null     # DOF names or indices to keep, e.g. [RightHand_x, RightHand_y, RightHand_z]
controlled_dofs: null
