"""Planners report (issue 20): the paper's leader against whole-body clearance, a CBF filter and a ZV shaper."""
