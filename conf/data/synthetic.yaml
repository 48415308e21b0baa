# Embedded default: seeded synthetic two-person interactions (no download).
name: synthetic
loader: synthetic
target_fps: 5.0
seed: 0
n_recordings: 192
