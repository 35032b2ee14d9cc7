"""Front ends of the transzone solver: the `transzone` command line (`app.cli`),
the dashboard (`app.web`), the figure builders they share (`app.figures`) and the
headless export (`app.export`); `app.quantities` and `app.outputs` below them all
(the README's layout section; `scripts/import_graph.py` checks the layering)."""
