"""The generalisation study: gains tuned on K scenarios, flown on held-out ones
(``python -m pso_payload.report.generalise``)."""
