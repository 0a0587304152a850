"""``python -m murkit.cli``: the same as the ``murkit`` console script."""

import sys

from murkit.cli import main

sys.exit(main())
