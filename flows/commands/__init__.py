"""One module per ``dtnplan`` sub-command."""
