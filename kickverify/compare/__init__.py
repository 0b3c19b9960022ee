"""Comparison: the feasibility audit and the MuJoCo replay with a ball."""
