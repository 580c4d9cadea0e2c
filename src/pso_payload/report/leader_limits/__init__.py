"""The leader-limit study: the leader's speed limit against J's speed floor, swing and clearance, and the planner's
evaluation point (``python -m pso_payload.report.leader_limits``)."""
