"""Start-up of the ``aerohandling`` command: ``--help``, ``--version``, ``evaluate --help``.

Each case runs as a fresh subprocess (the console script of this interpreter's environment,
as a user types it), interleaved with the references in every round so that machine load
hits all alike: ``python -c pass`` (the interpreter alone) and ``python -c "import numpy"``
(what any numerical import costs at least). Printed: the median wall time over the rounds,
the ratio to ``import numpy`` and the time above the bare interpreter.

Target (issue 15): <= 0.3 s for ``--help``/``--version`` and each ``aerohandling SUB --help``,
i.e. below ``import numpy``. The cause is tested without timing in ``tests/test_cli.py`` (no
numerical module imported); this script gives the figure.

Run: python benchmarks/bench_cli.py [--repeats 15]
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path


def _console_script() -> list[str]:
    here = Path(sys.executable).with_name("aerohandling")
    found = str(here) if here.exists() else shutil.which("aerohandling")
    if found is None:
        raise SystemExit("no `aerohandling` console script: pip install -e . first")
    return [found]


def _time(cmd: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=15, help="rounds (default 15)")
    ap.add_argument(
        "--all", action="store_true", help="also every SUB --help (demo, train, identify, ...)"
    )
    args = ap.parse_args()
    ah = _console_script()
    py = [sys.executable]
    cases: dict[str, list[str]] = {
        "python -c pass": [*py, "-c", "pass"],
        'python -c "import numpy"': [*py, "-c", "import numpy"],
        "aerohandling --help": [*ah, "--help"],
        "aerohandling --version": [*ah, "--version"],
        "aerohandling evaluate --help": [*ah, "evaluate", "--help"],
    }
    if args.all:
        for sub in ("demo", "train", "identify", "drive", "paper"):
            cases[f"aerohandling {sub} --help"] = [*ah, sub, "--help"]
    for cmd in cases.values():  # warm the file cache once
        _time(cmd)
    times: dict[str, list[float]] = {name: [] for name in cases}
    for _ in range(args.repeats):
        for name, cmd in cases.items():
            times[name].append(_time(cmd))
    med = {name: statistics.median(v) for name, v in times.items()}
    ref, bare = med['python -c "import numpy"'], med["python -c pass"]
    print(f"medians over {args.repeats} rounds (subprocess wall time, interleaved):")
    for name, m in med.items():
        print(
            f"  {name:34s} {1e3 * m:7.1f} ms   {m / ref:5.2f}x import numpy   "
            f"{1e3 * (m - bare):+7.1f} ms over the bare interpreter"
        )


if __name__ == "__main__":
    main()
