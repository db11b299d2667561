"""The problem itself: the core (model, scenarios, grids, feasibility), the registry of
methods, and our exact/convex solvers (assignment, paths, mission)."""
