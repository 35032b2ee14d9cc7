"""The `transzone` command line: one module per command (`solve`, `sweep`,
`cache`, `serve`, `export`), what they share (`options`: the case and cache
flags; `progress`; `exits`: the exit codes; `execution`: where sweep cells run)
and the parser (`main`). ``python -m app.cli`` runs it as the console script does.
"""

from .main import main

__all__ = ["main"]
