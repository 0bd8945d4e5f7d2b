"""The `deprover` command line: one sub-command per study or tool."""
