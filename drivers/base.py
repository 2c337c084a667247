"""The driver protocol: everything that steers implements it.

A driver is a block with one input, the environment's observation plus ``info``, and one
output, the action. It is reset with the ``info`` that the environment's ``reset`` returned
(the physical meaning of the action, the control period and, for privileged drivers, the
vehicle parameters), then asked for an action per step. Actions are in the environment's
normalised units ([-1, 1]); the physical scale is ``info["action_scale"]`` (rad/s of
steering-wheel rate or N m of steering-wheel torque, per ``info["action_mode"]``).

``info`` is typed (:mod:`aerohandling.envs.info`): every driver gets :class:`PublicInfo`
(``time`` s, ``dt`` s, ``speed`` m/s, ``action_mode``, ``action_scale``, ``distance`` m);
a driver with ``privileged = True`` gets :class:`PrivilegedInfo`, which adds ``state``
(20,), ``outputs`` (11,) (orders ``aerohandling.vehicle.STATES`` / ``OUTPUTS``),
``aero_loads`` (5,), ``aero_coefficients`` (3,), ``preview_distances`` and
``preview_curvature`` (K,) and, at reset only, ``vehicle_params``.

A driver that has run-time figures worth storing with each run (solver counts, fallbacks)
also implements :class:`ReportsDiagnostics`; the campaign runner stores them.

A driver that can steer N cars at once implements :class:`BatchDriver` (``reset_batch`` /
``act_batch``); campaigns then run a driver's seeds and configurations as one batch
(:func:`aerohandling.drivers.rollout.rollout_batch`). Any other driver is batched by
:class:`PerCarDriver`, one instance per car
(:func:`aerohandling.drivers.registry.build_batch_driver`).

A new driver needs no base class: any object with these members works, and campaigns and the
CLI can load it by ``module:Class`` or through the ``aerohandling.drivers`` entry point group
(``docs/extending.md``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Protocol, runtime_checkable

import numpy as np

from aerohandling.envs.info import PrivilegedInfo, PublicInfo

DriverInfo = PublicInfo | PrivilegedInfo


@runtime_checkable
class Driver(Protocol):
    """Steers one car. ``privileged`` drivers read the plant state from ``info``."""

    name: str
    privileged: bool

    def reset(self, info: DriverInfo, seed: int | None = None) -> None:
        """Start a new episode; ``info`` is what the environment's ``reset`` returned."""
        ...

    def act(self, observation: np.ndarray, info: DriverInfo) -> np.ndarray:
        """Action (shape (1,), float32, in [-1, 1]) for the current observation."""
        ...


@runtime_checkable
class ReportsDiagnostics(Protocol):
    """A driver with run-time figures (scalars) that are stored with each campaign run."""

    def diagnostics(self) -> Mapping[str, float]:
        """Scalar figures accumulated since the driver was built, e.g. solver counts."""
        ...


@runtime_checkable
class BatchDriver(Protocol):
    """Steers N cars at once, each as its own single driver would."""

    name: str
    privileged: bool

    def reset_batch(self, infos: Sequence[DriverInfo], seeds: Sequence[int]) -> None: ...

    def act_batch(
        self,
        observations: np.ndarray,
        infos: Sequence[DriverInfo],
        active: np.ndarray | None = None,
    ) -> np.ndarray:
        """(N, n_obs) float32 -> (N, 1) float32; row i bitwise equal to a single driver's act
        on car i after reset(infos[i], seeds[i]). ``active`` (N,) bool, or None for all: the
        cars still driving; a finished car's row is ignored, and the driver must not act for it
        (its state and run-time figures end where its run ended, as a single run's do).
        :func:`~aerohandling.drivers.rollout.rollout_batch` passes ``active`` once a car has
        finished, to drivers whose ``act_batch`` takes it."""
        ...


class PerCarDriver:
    """A :class:`BatchDriver` made of one :class:`Driver` per car (any driver batches so).

    Row i of :meth:`act_batch` is ``drivers[i].act(observations[i], infos[i])`` cast to
    float32 as a single env receives it. ``drivers`` may repeat one instance only for a
    driver without per-episode state.
    """

    def __init__(self, drivers: Sequence[Driver]) -> None:
        if not drivers:
            raise ValueError("PerCarDriver needs at least one driver (one per car)")
        self.drivers = list(drivers)
        self.name = self.drivers[0].name
        self.privileged = bool(self.drivers[0].privileged)
        mixed = [d.name for d in self.drivers if bool(d.privileged) != self.privileged]
        if mixed:  # one info kind for the whole batch
            raise ValueError(
                f"PerCarDriver: drivers {mixed} differ from {self.name!r} in privileged "
                f"(it is {self.privileged}); batch privileged and public drivers apart"
            )

    def __len__(self) -> int:
        return len(self.drivers)

    def reset_batch(self, infos: Sequence[DriverInfo], seeds: Sequence[int]) -> None:
        if not (len(infos) == len(seeds) == len(self.drivers)):
            raise ValueError(
                f"PerCarDriver {self.name!r} has {len(self.drivers)} drivers (one per car), got "
                f"{len(infos)} infos and {len(seeds)} seeds"
            )
        for d, info, seed in zip(self.drivers, infos, seeds, strict=True):
            d.reset(info, seed=int(seed))

    def act_batch(
        self,
        observations: np.ndarray,
        infos: Sequence[DriverInfo],
        active: np.ndarray | None = None,
    ) -> np.ndarray:
        out = np.zeros((len(self.drivers), 1), dtype=np.float32)
        for i, d in enumerate(self.drivers):
            if active is not None and not active[i]:
                continue  # its run has ended: no act, so its state and figures end there too
            a = np.asarray(d.act(observations[i], infos[i])).astype(np.float32)
            if a.size != 1:
                raise ValueError(
                    f"driver {self.name!r} (car {i}) returned an action of shape {a.shape}; "
                    "allowed: one value, shape (1,)"
                )
            out[i, 0] = a.reshape(-1)[0]
        return out

    def car_diagnostics(self, car: int) -> Mapping[str, float] | None:
        """Car ``car``'s driver's run-time figures (:class:`ReportsDiagnostics`), else None."""
        d = self.drivers[car]
        return dict(d.diagnostics()) if isinstance(d, ReportsDiagnostics) else None


__all__ = [
    "BatchDriver",
    "Driver",
    "DriverInfo",
    "PerCarDriver",
    "PrivilegedInfo",
    "PublicInfo",
    "ReportsDiagnostics",
]
