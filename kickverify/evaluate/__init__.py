"""Judging kicks: the feasibility audit, the impact model, the upper-bound figures."""
