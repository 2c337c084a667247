"""Rebuild ``comma2k19_rav4_segment.csv/.json`` from the raw comma2k19 streams.

Source: comma2k19 (MIT licence, ``LICENSE.comma2k19``; github.com/commaai/comma2k19),
Example_1, route b0c9d2329ad1606b|2018-08-02--08-34-47, segment 40: a 2017 Toyota RAV4 on a
highway. The raw streams are in ``comma2k19_raw/`` (numpy arrays; times in s, a common clock):

- ``CAN_speed``: vehicle speed, m/s, ~83 Hz;
- ``CAN_steering_angle``: steering-wheel angle, deg, left + (~83 Hz);
- ``IMU_gyro``, ``IMU_accelerometer``: the phone's IMU, ~104 Hz, in the phone frame
  (x forward, y right, z down), raw: no bias removed (``IMU_gyro_bias`` is the phone's own
  running estimate, shipped for comparison, not applied), no mounting calibration.

How the bundle is made (the recipe the shipped csv was made with; ``--check`` verifies it
reproduces the shipped columns t, v, delta_sw, r, ay, ax exactly as written, i.e. to the
6 decimals of the file, |error| <= 5e-7):

- time grid: ``numpy.arange(t0, t1, 0.01)`` on the streams' clock, t0 the latest stream start
  (the CAN speed's), t1 the earliest stream end; t = i / 100 from 0: 5999 samples, 0 to
  59.98 s;
- every signal linearly interpolated (``numpy.interp``) onto it;
- v = CAN speed; delta_sw = CAN steering angle in rad (x pi / 180);
- the IMU frame (x forward, y right, z down) is the ISO 8855 frame (x forward, y left, z up)
  turned 180 deg about x: a proper rotation, so an angular velocity (an axial vector) maps
  like a vector, (p, q, r)_ISO = (w_x, -w_y, -w_z)_phone, and so does the specific force:
  r = -gyro_z, ay = -accel_y, ax = accel_x;
- added here (issue #13): p = gyro_x (roll rate, ISO right side down +: a positive rotation
  about the forward axis lowers the right side in both frames), q = -gyro_y (pitch rate, ISO
  nose down +; the phone's +y rotation, about its right-pointing axis, lifts the nose);
- columns written with ``%.3f`` (t) and ``%.6f`` (the rest), as the original file.

The phone frame is the phone's, not the car's: a mount tilt of a few degrees leaks the roll
rate into the yaw gyro (r_phone ~ r + tilt x p), which is why p ships.

Run: ``python data/real/make_comma2k19.py [--check] [--out DIR]`` (default: write beside this
script; ``--check`` writes nothing and compares with the shipped csv).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
RAW = HERE / "comma2k19_raw"
NAME = "comma2k19_rav4_segment"
FS = 100.0  # Hz
COLUMNS = ("t", "v", "delta_sw", "r", "ay", "ax", "p", "q")
SHIPPED = ("t", "v", "delta_sw", "r", "ay", "ax")  # the columns of the original bundle
STREAMS = ("CAN_speed", "CAN_steering_angle", "IMU_gyro", "IMU_accelerometer")


def _load(name: str) -> tuple[np.ndarray, np.ndarray]:
    t = np.load(RAW / f"{name}_t.npy")
    v = np.load(RAW / f"{name}_value.npy")
    return t, v


def build() -> dict[str, np.ndarray]:
    """The bundle's columns from the raw streams (SI, ISO 8855)."""
    streams = {k: _load(k) for k in STREAMS}
    t0 = max(t[0] for t, _ in streams.values())
    t1 = min(t[-1] for t, _ in streams.values())
    # numpy's arange on the absolute clock, as the original: it steps by the float difference
    # of its first two values, (t0 + 0.01) - t0, which is 0.01 only to ~1e-12 s, so sample i
    # sits up to ~5e-8 s off t0 + i / 100; grid = t0 + i / 100 instead misses the shipped ay
    # and ax by up to 3e-6 and 8e-6 (their slopes are large), beyond the 6 decimals
    grid = np.arange(t0, t1, 1.0 / FS)
    t = np.arange(grid.size) / FS

    def at(name: str, col: int | None = None) -> np.ndarray:
        ts, vs = streams[name]
        vs = vs.reshape(len(ts), -1)
        return np.interp(grid, ts, vs[:, 0 if col is None else col])

    gyro = [at("IMU_gyro", k) for k in range(3)]
    acc = [at("IMU_accelerometer", k) for k in range(3)]
    return {
        "t": t,
        "v": at("CAN_speed"),
        "delta_sw": np.deg2rad(at("CAN_steering_angle")),
        "r": -gyro[2],
        "ay": -acc[1],
        "ax": acc[0],
        "p": gyro[0],
        "q": -gyro[1],
    }


def csv_text(cols: dict[str, np.ndarray], names=COLUMNS) -> str:
    fmt = {"t": "{:.3f}"}
    lines = [",".join(names)]
    rows = zip(*(cols[k] for k in names), strict=True)
    f = [fmt.get(k, "{:.6f}") for k in names]
    for row in rows:
        lines.append(",".join(ff.format(x) for ff, x in zip(f, row, strict=True)))
    return "\n".join(lines) + "\n"


def sidecar(old: dict) -> dict:
    meta = json.loads(json.dumps(old))
    meta["signals"]["p"] = {"unit": "rad/s", "role": "output"}
    meta["signals"]["q"] = {"unit": "rad/s", "role": "output"}
    desc = meta["description"]
    extra = (
        " p = gyro_x (roll rate, ISO right side down +) and q = -gyro_y (pitch rate, ISO nose "
        "down +), raw like r: the phone's roll rate, which a mount tilt leaks into its yaw "
        "gyro. Rebuilt by make_comma2k19.py."
    )
    if "p = gyro_x" not in desc:
        meta["description"] = (
            desc.replace(" Raw streams are in comma2k19_raw/.", "")
            + extra
            + (" Raw streams are in comma2k19_raw/.")
        )
    return meta


def check(shipped_csv: Path) -> float:
    """Largest |difference| of the shipped columns (the text compared after formatting)."""
    cols = build()
    ship = np.loadtxt(shipped_csv, delimiter=",", skiprows=1)
    header = shipped_csv.read_text().splitlines()[0].split(",")
    worst = 0.0
    for k in SHIPPED:
        diff = np.max(np.abs(cols[k] - ship[:, header.index(k)]))
        worst = max(worst, float(diff))
        print(f"{k:9s} max |rebuilt - shipped| = {diff:.2e}")
    ours = csv_text(cols, SHIPPED).splitlines()
    theirs = [
        ",".join(row[header.index(k)] for k in SHIPPED)
        for row in (ln.split(",") for ln in shipped_csv.read_text().splitlines())
    ]
    same = ours == theirs
    print(f"text of the shipped columns identical: {same} ({len(ours) - 1} rows)")
    return worst if same else math.inf


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="compare with the shipped csv only")
    ap.add_argument("--out", type=Path, default=HERE, help="folder to write the bundle to")
    args = ap.parse_args(argv)
    shipped = HERE / f"{NAME}.csv"
    if args.check:
        worst = check(shipped)
        return 0 if worst <= 5e-7 else 1
    from aerohandling.core.files import atomic_write_text

    old = json.loads((HERE / f"{NAME}.json").read_text())
    args.out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(args.out / f"{NAME}.csv", csv_text(build()))
    atomic_write_text(args.out / f"{NAME}.json", json.dumps(sidecar(old), indent=1))
    print(f"wrote {args.out / NAME}.csv/.json")
    return 0


if __name__ == "__main__":
    sys.exit(main())
