# Buetepage human-robot (ABB YuMi) recordings (../shared/data/buetepage_hr).
name: buetepage_hr
loader: buetepage_hr
target_fps: 5.0
path: ../shared/data/buetepage_hr/traj_data.npz
allow_pickle: true
observed_dofs: null     # DOF names or indices to keep, e.g. [RightHand_x, RightHand_y, RightHand_z]
controlled_dofs: null
frame: recorded      # the robot side is joint angles: agent/robot are refused
up_axis: z          # x | y | z | -x | -y | -z | auto (detected from the first frames)
label_map: null     # {from: to} renames interactions, e.g. {hug: embrace}; aliases (waving, hand_shake...) are built in
