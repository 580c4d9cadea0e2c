"""Report stage: the shared framework (core/) and one folder per study (paper/, budget/, generalise/, reference/,
leader_limits/), each collect -> numbers -> render, the prose in its templates/."""
