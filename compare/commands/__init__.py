"""One module per ``uavfog`` subcommand; each has ``register(subparsers)``."""
