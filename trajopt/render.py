"""``python -m trajopt.render worlds|delivery ...``: the same as ``trajopt render``."""

import sys

from .io.render import main

__all__ = ["main"]

if __name__ == "__main__":
    sys.exit(main())
