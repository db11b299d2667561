"""The ``uavfog`` console script: the install check (``uavfog._install``, when this package
is imported), then ``compare.cli.main`` with ``--version``."""

from __future__ import annotations

import uavfog


def main(argv: list[str] | None = None) -> int:
    """The command line (``argv`` None: ``sys.argv``, whose time limits start at the process start)."""
    from compare.cli import main as run
    from compare.cli import process_start

    return run(argv, version=uavfog.__version__, started=process_start() if argv is None else None)
