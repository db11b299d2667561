"""The paper's algorithms: RAN, GA, PSO (Algorithm 1), CA (``assignment``), ACO (Algorithm 2)
and OMPL's sampling planners (``paths``). TDO (Algorithm 3) lives in ``formulations.mission``."""
