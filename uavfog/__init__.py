"""uavfog: the front door over ``formulations`` (model, exact and certified solvers),
``heuristics`` (the paper's algorithms) and ``compare`` (CLI, sweeps, figures)."""

__version__ = "0.2.0"
