from compare.cli import main
from formulations.core.version import version

raise SystemExit(main(version=version()))
