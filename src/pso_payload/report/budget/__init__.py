"""The budget study: best J and success rate against evaluations (``python -m pso_payload.report.budget``)."""
