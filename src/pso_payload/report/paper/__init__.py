"""The paper report: Figures 3-6, results, gains and statistics against the paper (``python -m pso_payload.report``)."""
