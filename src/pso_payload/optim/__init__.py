"""Optimisation stage: one interface (base.py), one module per optimiser, the registry of variants."""
