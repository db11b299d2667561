"""The one logger hierarchy of uavfog (docs/interface.md "Logging").

Every module logs to ``logging.getLogger("uavfog.<module>")`` (``get_logger(__name__)``),
so ``logging.getLogger("uavfog")`` controls them all: INFO says what is being solved, with
which method, settings and size; DEBUG what happens inside a solver. Library code never
adds handlers or sets levels; the CLI does (``-v``, ``-vv``, ``-q``), a notebook or script
may (with the standard ``logging`` set-up, at INFO). A solver prints its own log (Clarabel,
HiGHS, IPOPT, OMPL) when its module's logger is enabled for DEBUG (``solver_output``).
"""

from __future__ import annotations

import logging

ROOT = "uavfog"


def get_logger(module: str) -> logging.Logger:
    """The logger of ``module`` (a dotted module name) under ``uavfog``."""
    return logging.getLogger(f"{ROOT}.{module}")


def solver_output(logger: logging.Logger) -> bool:
    """Whether a solver called under ``logger`` should print its own log (DEBUG enabled)."""
    return logger.isEnabledFor(logging.DEBUG)
