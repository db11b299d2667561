"""The ``uavfog`` console script: the install check (``uavfog._install``, when this package
is imported), then ``compare.cli.main`` with ``--version``."""

from __future__ import annotations

import uavfog


def main(argv: list[str] | None = None) -> int:
    """The command line. ``argv`` None: ``sys.argv``, as the console script, whose time limits
    start at the process start and which ends the process (``compare.cli.exit_process``);
    else the exit code."""
    from compare.cli import exit_process, process_start
    from compare.cli import main as run

    if argv is not None:
        return run(argv, version=uavfog.__version__)
    exit_process(run(version=uavfog.__version__, started=process_start()))
