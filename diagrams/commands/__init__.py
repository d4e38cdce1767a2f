"""The `rgb2dmp` command and its subcommands: argument parsing and printing only."""
