"""``python -m aerohandling.cli``: the same as the ``aerohandling`` console script."""

import sys

from aerohandling.cli import main

sys.exit(main())
