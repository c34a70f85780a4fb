"""``python -m fdem_analysis``: see :mod:`fdem_analysis.cli`."""

import sys

from .cli import main

sys.exit(main())
