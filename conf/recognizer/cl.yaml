# @package _global_
# recognizer=cl: the recognition axis; the same as model=cl (conf/model/cl.yaml), which the
# resolved config keeps under model.* so records, cache keys and model.* overrides stay as they were.
defaults:
  - override /model: cl
recognizer:
  name: cl              # checked against model.name: recognizer=X with model=Y is an error
