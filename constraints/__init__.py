"""The limits a payload-carrying UAV must respect (paper Table 4, section 3.2).

Later: one object per constraint with its QP rows, CasADi expression, toppra constraint and
sample check (DESIGN.md).
"""

import logging

from .limits import Limits

logging.getLogger(__name__).addHandler(logging.NullHandler())

__all__ = ["Limits"]
