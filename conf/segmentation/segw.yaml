# SegW: segment classes with inverse-frequency class weights (thesis eq. 3.2).
defaults:
  - seg
  - _self_
name: segw
setting: segw
