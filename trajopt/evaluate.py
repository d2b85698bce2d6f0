"""``python -m trajopt.evaluate [--tables 5,6,7,8,9] [--runs N] [--quick] [--scheduler ADDRESS]
[--out DIR]``: the same as ``trajopt evaluate`` (see :mod:`trajopt.evaluation`)."""

import sys

from .io.evaluate_cmd import main

__all__ = ["main"]

if __name__ == "__main__":
    sys.exit(main())
