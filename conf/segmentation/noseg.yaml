# NoSeg: one class per interaction (4), one BIP per interaction.
defaults:
  - seg
  - _self_
name: noseg
setting: noseg
