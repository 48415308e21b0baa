# A pickle-free regen_bench archive (.npz), e.g. written by `regen-data convert`.
name: archive
loader: archive
target_fps: 5.0
path: ???
