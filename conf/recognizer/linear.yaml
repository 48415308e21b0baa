# @package _global_
# recognizer=linear: the recognition axis; the same as model=linear (conf/model/linear.yaml), which the
# resolved config keeps under model.* so records, cache keys and model.* overrides stay as they were.
defaults:
  - override /model: linear
recognizer:
  name: logreg              # = model.name of conf/model/linear.yaml; recognizer=X with model=Y is an error
