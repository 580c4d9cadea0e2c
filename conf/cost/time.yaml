# The paper's cost alone, eq (24): J = int t |e| dt [m s^2] (no reward for clearance).
kind: time
