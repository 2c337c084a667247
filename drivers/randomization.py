"""Scenario and disturbance randomisation for training the learned driver.

The batched env runs one option set per plant batch (scenario, configuration, speed, ...), so
randomisation works on groups of cars: the N cars of the training batch are split into
``groups`` groups, and each group drives one option set drawn from the ranges below. With
``every`` > 0 the draws are renewed every ``every`` env-steps (at the end of a rollout: the
running episodes end there, bootstrapped as truncated), so that over a run the policy sees
many combinations. Draws are deterministic: round k of a run with seed s uses
``numpy.random.default_rng([s, k])``, each group's env seeds come from the same sequence.

Scenarios are allotted to the groups in proportion to their weights (largest remainder, so
that a scenario of weight 1/4 drives a quarter of the groups in every round, not a random
share); the order of the groups is then shuffled. Configuration and road class are drawn
uniformly from their lists, turbulence intensity, speed and the event's size (env option
``event_scale``: gust velocity, lane-change shift) uniformly from their ranges. On
the periodic ``oval`` a group starts at a uniform ``start_distance`` over the lap, so that
10 s episodes reach its curves; the other scenarios start at 0, where their events are laid
out (gust zone at 100 m, lane change at 200 m).

Validated with pydantic: a bad value raises :class:`aerohandling.core.config.ConfigError`
naming the field (``randomization (--randomize).<field>``) and what is allowed.
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from aerohandling.core.catalog import CONFIGURATIONS

SOURCE = "randomization (--randomize)"
# closed-loop scenarios (weave is open loop: the env steers itself)
TRAIN_SCENARIOS = ("straight", "oval", "crosswind_gust", "lane_change")
ScenarioName = Literal["straight", "oval", "crosswind_gust", "lane_change"]
OVAL_LAP = 5000.0  # m, about; start distances wrap on the periodic lane


def _ordered_within(
    v: tuple[float, float], low: float, high: float, unit: str = ""
) -> tuple[float, float]:
    """``v`` as [lo, hi] with low <= lo <= hi <= high, else ValueError saying so."""
    if not low <= v[0] <= v[1] <= high:
        raise ValueError(
            f"must be [lo, hi]{unit} with {low:g} <= lo <= hi <= {high:g}, got {list(v)}"
        )
    return v


class Randomization(BaseModel):
    """Ranges of the per-group environment options (see the module docstring); SI units
    unless the name says otherwise."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    groups: int = Field(8, ge=1)  # option sets per round; each drives ~n_envs/groups cars
    every: int = Field(0, ge=0)  # env-steps between new draws; 0: drawn once
    scenarios: dict[ScenarioName, float] = {"straight": 1.0}  # weights
    configurations: tuple[str, ...] = ("baseline",)
    turbulence_intensity: tuple[float, float] = (0.0, 0.0)  # sigma_v / U, [lo, hi]
    road_classes: tuple[Literal["none", "A", "B", "C"], ...] = ("none",)
    speed_kmh: tuple[float, float] = (120.0, 120.0)  # [lo, hi]
    # size of the gust / lane change relative to the shipped one (env option event_scale)
    event_scale: tuple[float, float] = (1.0, 1.0)  # [lo, hi]

    @field_validator("scenarios")
    @classmethod
    def _weights(cls, v: dict[str, float]) -> dict[str, float]:
        if any(w < 0 for w in v.values()) or not sum(v.values()) > 0:
            raise ValueError(f"weights must be >= 0 with a positive sum, got {v}")
        return {k: w for k, w in v.items() if w > 0}

    @field_validator("configurations")
    @classmethod
    def _configurations(cls, v: tuple[str, ...]) -> tuple[str, ...]:
        if not v:
            raise ValueError(f"needs at least one configuration, e.g. {list(CONFIGURATIONS)}")
        return v

    @field_validator("road_classes")
    @classmethod
    def _roads(cls, v: tuple[str, ...]) -> tuple[str, ...]:
        if not v:
            raise ValueError("needs at least one road class ('none' for a flat road)")
        return v

    @field_validator("turbulence_intensity")
    @classmethod
    def _turbulence(cls, v: tuple[float, float]) -> tuple[float, float]:
        return _ordered_within(v, 0.0, 0.3)

    @field_validator("speed_kmh")
    @classmethod
    def _speed(cls, v: tuple[float, float]) -> tuple[float, float]:
        return _ordered_within(v, 20.0, 250.0, " km/h")

    @field_validator("event_scale")
    @classmethod
    def _event(cls, v: tuple[float, float]) -> tuple[float, float]:
        return _ordered_within(v, 0.0, 2.0)

    @model_validator(mode="after")
    def _enough_groups(self) -> Randomization:
        if len(self.scenarios) > self.groups:
            raise ValueError(
                f"{len(self.scenarios)} scenarios need at least as many groups, got "
                f"groups={self.groups}"
            )
        return self

    # -- draws ----------------------------------------------------------------------------
    def group_sizes(self, n_envs: int) -> list[int]:
        """Cars per group: ``n_envs`` split as evenly as possible (the first groups one more)."""
        q, r = divmod(int(n_envs), self.groups)
        return [q + (g < r) for g in range(self.groups)]

    def allot(self) -> list[str]:
        """Scenario per group, in proportion to the weights (largest remainder; ties in the
        order of :data:`TRAIN_SCENARIOS`), every weighted scenario at least once."""
        names = [s for s in TRAIN_SCENARIOS if s in self.scenarios]
        total = sum(self.scenarios.values())
        quota = {s: self.groups * self.scenarios[s] / total for s in names}
        count = {s: max(1, int(quota[s])) for s in names}
        while sum(count.values()) > self.groups:  # the at-least-one rule took too many
            s = max((s for s in names if count[s] > 1), key=lambda s: count[s] - quota[s])
            count[s] -= 1
        for s in sorted(names, key=lambda s: -(quota[s] - count[s]))[
            : self.groups - sum(count.values())
        ]:
            count[s] += 1
        return [s for s in names for _ in range(count[s])]

    def draw(self, seed: int, round_: int) -> list[tuple[dict[str, Any], int]]:
        """Round ``round_``'s (environment options, env seed) per group, deterministic."""
        rng = np.random.default_rng([int(seed), int(round_)])
        scenarios = list(self.allot())
        rng.shuffle(scenarios)
        out = []
        for sc in scenarios:
            road = self.road_classes[int(rng.integers(len(self.road_classes)))]
            opts: dict[str, Any] = {
                "scenario": sc,
                "configuration": self.configurations[int(rng.integers(len(self.configurations)))],
                "turbulence_intensity": float(rng.uniform(*self.turbulence_intensity)),
                "road_class": None if road == "none" else road,
                "speed_kmh": float(rng.uniform(*self.speed_kmh)),
                "start_distance": float(rng.uniform(0.0, OVAL_LAP)) if sc == "oval" else 0.0,
                "event_scale": float(rng.uniform(*self.event_scale)),
            }
            out.append((opts, int(rng.integers(0, 2**31))))
        return out

    def corners(self) -> list[dict[str, Any]]:
        """Option sets that together touch every listed value and range end (to validate
        each against the env before training)."""
        out = []
        for sc in self.scenarios:
            for conf in self.configurations:
                for road in self.road_classes:
                    for i in (0, 1):
                        out.append({
                            "scenario": sc,
                            "configuration": conf,
                            "road_class": None if road == "none" else road,
                            "turbulence_intensity": self.turbulence_intensity[i],
                            "speed_kmh": self.speed_kmh[i],
                            "event_scale": self.event_scale[i],
                        })  # fmt: skip
        return out


def parse_randomization(data: dict[str, Any]) -> Randomization:
    """``data`` (``--randomize KEY=VALUE`` pairs, or a mapping) as :class:`Randomization`;
    ConfigError naming the field otherwise."""
    from aerohandling.core.config import validate_mapping

    return validate_mapping(dict(data), Randomization, SOURCE)
