"""Command line, experiment sweeps, results store, figures and gap analysis.

Importing ``compare`` registers the paper's heuristics and missions (``heuristics.methods``):
every name the command line, the library API and the sweeps resolve is known without
relying on installed entry points."""

from heuristics import methods as _paper_methods  # noqa: F401  (registers on import)
