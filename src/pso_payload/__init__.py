"""pso-payload: PSO-tuned improved artificial potential fields for aerial payload transport.

Rebuilds Rezaei Lori, "Optimal Path Planning for Aerial Load Transportation in Complex
Environments using PSO-Improved Artificial Potential Fields". One module per part of the paper:
plant (§II), obstacles/layouts, leader (§III.A.1), pso (§III.A.2), position_control (§III.B),
attitude_control (§III.C), closed_loop (§IV), tracking and report (the pipeline).
"""

__version__ = "0.1.0"
