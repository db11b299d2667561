"""The problem itself: model, scenarios, grids, and exact/convex solvers."""
