# @package _global_
# recognizer=rwae_cl: the recognition axis; the same as model=rwae_cl (conf/model/rwae_cl.yaml), which the
# resolved config keeps under model.* so records, cache keys and model.* overrides stay as they were.
defaults:
  - override /model: rwae_cl
recognizer:
  name: rwae_cl              # checked against model.name: recognizer=X with model=Y is an error
