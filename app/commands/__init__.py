"""Sub-commands of the `emma` CLI, one module each, each with `register(subparsers)`."""
