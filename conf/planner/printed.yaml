# Eq (19) as printed: r'' = F, no damping and no speed/acceleration limits (other fields as in
# leader.LeaderParams()).
damping: 0.0
v_max: .inf
a_max: .inf
