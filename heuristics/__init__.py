"""The paper's algorithms: RAN, GA, PSO (Algorithm 1), CA, ACO (Algorithm 2), TDO (Algorithm 3)."""
