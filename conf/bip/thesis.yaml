# The thesis's BIP setting literally: the controlled agent is never observed,
# not even its starting pose (bip=thesis).
defaults:
  - default
  - _self_
anchor: false
