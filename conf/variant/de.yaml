# Differential-evolution baseline (scipy, same budget: particles x iterations evaluations); see
# docs/_pso.md. w, c1, c2 do not apply.
name: de
