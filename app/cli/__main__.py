"""``python -m app.cli``: the `transzone` console script."""

import sys

from .main import main

sys.exit(main())
