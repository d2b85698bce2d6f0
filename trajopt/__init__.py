"""trajopt: payload-aware trajectory planning for cargo drones.

Light at import: the worlds and metrics load numpy only; solvers load where they are used.
"""

import logging

from constraints import Limits

logging.getLogger(__name__).addHandler(logging.NullHandler())

__version__ = "0.1.0"
__all__ = ["Limits", "__version__"]
