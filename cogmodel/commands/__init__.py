"""One module per ``cogmodel`` subcommand (see cogmodel.cli)."""
