# Seg: per-timestep segment classes (7), unweighted cross-entropy.
name: seg
setting: seg
zcv_threshold: null     # null: the data package's default
segment_source: auto    # auto | annotations | zcv
