"""The ``uavfog`` console script: the install check (``uavfog._install``, when this package
is imported), then ``compare.cli.main`` with ``--version``."""

from __future__ import annotations

import uavfog


def main(argv: list[str] | None = None) -> int:
    from compare.cli import main as run

    return run(argv, version=uavfog.__version__)
