"""``python -m aerohandling.cli``: the same as the ``aerohandling`` console script."""

import sys

from aerohandling.cli import main

if __name__ == "__main__":  # importing the module (e.g. walking the package) runs nothing
    sys.exit(main())
