"""Progress bars of the long jobs (campaigns, training, identification, the paper).

One rule for all of them: a tqdm bar on stderr (stdout keeps the results, so it can be piped),
drawn only where stderr is a terminal (tqdm's ``disable=None``: no carriage-return noise in
logs and CI), and none at all with ``enabled=False`` (the commands' ``--no-progress``).
tqdm is imported when a bar is made, not with this module.
"""

from __future__ import annotations

import sys
from typing import Any


def progress_bar(
    total: float | None = None,
    desc: str | None = None,
    unit: str = "it",
    enabled: bool = True,
    **kwargs: Any,
) -> Any:
    """A ``tqdm`` bar on stderr (see the module docstring); ``kwargs`` go to ``tqdm``."""
    from tqdm import tqdm

    return tqdm(
        total=total,
        desc=desc,
        unit=unit,
        file=sys.stderr,
        dynamic_ncols=True,
        disable=None if enabled else True,
        **kwargs,
    )


__all__ = ["progress_bar"]
