from compare.cli import main, process_start
from formulations.core.version import version

raise SystemExit(main(version=version(), started=process_start()))
