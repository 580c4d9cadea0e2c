# Eq (19) as printed: r'' = F, no damping and no speed/acceleration limits.
defaults:
  - default
  - _self_
damping: 0.0
v_max: .inf
a_max: .inf
