# Beyond the thesis (bip=anchored): a freshly started primitive is conditioned once
# on every DOF, the observed agent's AND the robot's own current command, then on
# the observed agent only (see README, "anchoring").
defaults:
  - default
  - _self_
anchor: true
