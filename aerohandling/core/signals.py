"""Signal measures defined once for every layer: the drivers' training evaluation and the
evaluation metrics both use these (the drivers may not import the evaluation package)."""

from __future__ import annotations

from typing import Any

import numpy as np


def sdlp(y: Any) -> float:
    """Standard deviation of lateral position (SDLP), m.

    ``y``: lateral offset in the lane (m), a 1-D record. The population standard deviation
    (``np.std``, ddof = 0) over the whole record, no detrending.
    """
    return float(np.std(y))
