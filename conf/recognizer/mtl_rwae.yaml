# @package _global_
# recognizer=mtl_rwae: the recognition axis; the same as model=mtl_rwae (conf/model/mtl_rwae.yaml), which the
# resolved config keeps under model.* so records, cache keys and model.* overrides stay as they were.
defaults:
  - override /model: mtl_rwae
recognizer:
  name: mtl_rwae              # checked against model.name: recognizer=X with model=Y is an error
