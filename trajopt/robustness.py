"""``python -m trajopt.robustness [--out DIR] [--scenarios NAMES] [--seed N]``: the same as
``trajopt robustness`` (the scenarios of paper section 5.4, :mod:`trajopt.disturbances`)."""

import sys

from .io.robustness_cmd import main

__all__ = ["main"]

if __name__ == "__main__":
    sys.exit(main())
