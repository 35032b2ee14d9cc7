"""Front ends of the transzone solver: the `transzone` command line (app.cli)."""
