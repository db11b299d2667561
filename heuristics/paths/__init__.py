"""Sampling and swarm planners: ACO (the paper's Algorithm 2) and OMPL's grid-free planners."""
