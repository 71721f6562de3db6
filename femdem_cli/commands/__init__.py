"""One module per subcommand; each registers itself on :data:`femdem_cli.commands.common.app`."""
