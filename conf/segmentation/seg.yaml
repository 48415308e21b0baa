# Seg: per-timestep segment classes (7), unweighted cross-entropy.
name: seg
setting: seg
zcv_threshold: null     # all_dofs only; null: the data package's default
segment_source: auto    # auto | annotations | zcv
zcv_method: motion      # motion (per-agent speed, relative band, structure repair) | all_dofs (thesis: every z-scored DOF below zcv_threshold)
label_file: null        # CSV of segments (regen-data segment --out labels.csv), overrides ZCV/annotations
