# The public Buetepage et al. human-human CSVs (hh/p1, hh/p2, hh/segmentation).
name: buetepage
loader: buetepage
target_fps: 5.0
root: ???
observed_dofs: null     # DOF names or indices to keep, e.g. [RightHand_x, RightHand_y, RightHand_z]
controlled_dofs: null
frame: recorded      # lab-frame motion capture, as in the thesis | agent | robot (the controlled agent's first-frame body frame)
up_axis: z          # x | y | z | -x | -y | -z | auto (detected from the first frames)
label_map: null     # {from: to} renames interactions, e.g. {hug: embrace}; aliases (waving, hand_shake...) are built in
