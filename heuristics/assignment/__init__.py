"""The paper's assignment heuristics: RAN, GA, PSO (Algorithm 1) and CA, with the shared
encoding and swarm termination (docs/model.md section 8)."""
