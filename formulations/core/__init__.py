"""The core every method shares: the model (the only place costs are computed), scenarios,
grids, feasibility (repair and normalize), results and errors (docs/architecture.md)."""
