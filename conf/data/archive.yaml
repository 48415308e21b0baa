# A pickle-free regen_bench archive (.npz), e.g. written by `regen-data convert`.
name: archive
loader: archive
target_fps: 5.0
path: ???
observed_dofs: null     # DOF names or indices to keep, e.g. [RightHand_x, RightHand_y, RightHand_z]
controlled_dofs: null
frame: robot         # recorded | agent | robot (both agents in the controlled agent's first-frame body frame)
up_axis: auto          # x | y | z | -x | -y | -z | auto (detected from the first frames)
label_map: null     # {from: to} renames interactions, e.g. {hug: embrace}; aliases (waving, hand_shake...) are built in
