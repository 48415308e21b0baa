# Embedded default: seeded synthetic two-person interactions (no download).
name: synthetic
loader: synthetic
target_fps: 5.0
seed: 0
n_recordings: 192
observed_dofs: null     # DOF names or indices to keep, e.g. [RightHand_x, RightHand_y, RightHand_z]
controlled_dofs: null
frame: robot         # recorded | agent | robot (both agents in the controlled agent's first-frame body frame)
up_axis: z          # x | y | z | -x | -y | -z | auto (detected from the first frames)
label_map: null     # {from: to} renames interactions, e.g. {hug: embrace}; aliases (waving, hand_shake...) are built in
