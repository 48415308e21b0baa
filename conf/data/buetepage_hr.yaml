# Buetepage human-robot (ABB YuMi) recordings (../shared/data/buetepage_hr).
name: buetepage_hr
loader: buetepage_hr
target_fps: 5.0
path: ../shared/data/buetepage_hr/traj_data.npz
allow_pickle: true
observed_dofs: null     # DOF names or indices to keep, e.g. [RightHand_x, RightHand_y, RightHand_z]
controlled_dofs: null
