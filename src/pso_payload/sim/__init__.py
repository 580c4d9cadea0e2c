"""Simulation stage: plant (§II), obstacles and layouts, IAPF leader (§III.A.1), sliding-mode and
PID control (§III.B-C), the batched closed-loop kernel and fitness (§IV), hover stability."""
