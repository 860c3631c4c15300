"""CLI subcommands, one module each (see smartcup.cli)."""
