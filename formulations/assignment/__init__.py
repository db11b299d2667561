"""Exact and convex solvers of the joint assignment problem (docs/model.md section 5):
per-task tables, the relaxation, the MILP, the NLP polish and ``best``."""
