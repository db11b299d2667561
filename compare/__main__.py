from compare.cli import exit_process, main, process_start
from formulations.core.version import version

exit_process(main(version=version(), started=process_start()))
