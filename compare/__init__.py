"""Command line, experiment sweeps, results store, figures and gap analysis."""
