# NuiSI human-human recordings, preprocessed (../shared/data/nuisi). Legacy
# pickled object arrays: loading needs an explicit allow_pickle: true.
name: nuisi
loader: nuisi
target_fps: 5.0
path: ../shared/data/nuisi/traj_data.npz
allow_pickle: true
observed_dofs: null     # DOF names or indices to keep, e.g. [RightHand_x, RightHand_y, RightHand_z]
controlled_dofs: null
frame: recorded      # already per-agent framed: robot/agent would re-frame each recording by its arm centroids
up_axis: z          # x | y | z | -x | -y | -z | auto (detected from the first frames)
label_map: null     # {from: to} renames interactions, e.g. {hug: embrace}; aliases (waving, hand_shake...) are built in
