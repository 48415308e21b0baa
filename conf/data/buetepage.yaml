# The public Buetepage et al. human-human CSVs (hh/p1, hh/p2, hh/segmentation).
name: buetepage
loader: buetepage
target_fps: 5.0
root: ???
