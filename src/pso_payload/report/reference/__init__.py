"""The reference optima: the best known J per layout and reports/reference/ (``python -m pso_payload.report.reference``)."""
