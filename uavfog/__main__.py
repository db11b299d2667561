"""``python -m uavfog``: the ``uavfog`` program."""

from uavfog.cli import main

raise SystemExit(main())
