"""Campaigns: configurations x drivers x seeds x scenarios, from a YAML file.

The same seed drives the same turbulence, road, wake noise and initial state for every
configuration (common random numbers, see ``aerohandling.envs.lane_keep``), so comparisons between
configurations are paired by seed. Each run is independent and seeded: serial, process-pool
and Ray backends give bit-identical metrics.

Campaign file (YAML)::

    name: default
    reference: baseline                    # the configuration the others are compared with
    configurations: [baseline, combi_lamp_vg]
    drivers:                               # label -> {type, options}
      mpc: {type: mpc}
      human: {type: two_point, profile: average}
    seeds: 10                              # or an explicit list
    env: {road_class: A}                   # options for every run (aerohandling.envs.config)
    scenarios:                             # label -> {scenario, duration, env, drivers}
      straight: {scenario: straight, duration: 60}
      weave: {scenario: weave, duration: 30, drivers: [open_loop]}
    verdicts:                              # declared before the run: attribute -> metric
      straight_line_stability: {metric: yaw_rate_rms, scenario: straight}
"""

from __future__ import annotations

import itertools
import subprocess
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from aerohandling import __version__
from aerohandling.core.config import ConfigError, config_path, read_yaml, validate_mapping
from aerohandling.envs.config import CONFIGURATIONS, LaneKeepConfig
from aerohandling.envs.scenarios import SCENARIOS
from aerohandling.evaluation.metrics import METRICS

from .store import RunKey

ATTRIBUTES = ("straight_line_stability", "steering_effort", "yaw_response", "linearity")
DRIVER_TYPES = ("mpc", "two_point", "crossover", "learned", "open_loop")
_FIXED_ENV = {"privileged_info", "configuration", "scenario"}


class DriverSpec(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    type: str
    profile: str | None = None  # human driver profile name
    path: str | None = None  # learned policy file
    options: dict[str, Any] = Field(default_factory=dict)

    @field_validator("type")
    @classmethod
    def _known(cls, v: str) -> str:
        if v not in DRIVER_TYPES:
            raise ValueError(f"unknown driver type {v!r}: allowed {list(DRIVER_TYPES)}")
        return v


class ScenarioSpec(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    scenario: str
    duration: float = Field(60.0, gt=0.0, le=3600.0)
    env: dict[str, Any] = Field(default_factory=dict)
    drivers: list[str] | None = None  # driver labels; None: all

    @field_validator("scenario")
    @classmethod
    def _known(cls, v: str) -> str:
        if v not in SCENARIOS:
            raise ValueError(f"unknown scenario {v!r}: allowed {list(SCENARIOS)}")
        return v


class VerdictSpec(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    metric: str
    scenario: str

    @field_validator("metric")
    @classmethod
    def _known(cls, v: str) -> str:
        if v not in METRICS:
            raise ValueError(f"unknown metric {v!r}: allowed {sorted(METRICS)}")
        if METRICS[v].lower_is_better is None:
            raise ValueError(f"metric {v!r} has no better direction; it cannot decide a verdict")
        return v


class CampaignSpec(BaseModel):
    """A validated campaign (see the module docstring)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str
    description: str = ""
    reference: str = "baseline"
    configurations: list[str]
    drivers: dict[str, DriverSpec]
    seeds: int | list[int] = 10
    env: dict[str, Any] = Field(default_factory=dict)
    scenarios: dict[str, ScenarioSpec]
    verdicts: dict[str, VerdictSpec] = Field(default_factory=dict)
    metrics: list[str] | None = None  # None: every metric the scenario supports
    bootstrap: int = Field(2000, ge=100, le=100_000)
    confidence: float = Field(0.95, gt=0.5, lt=1.0)

    @field_validator("configurations")
    @classmethod
    def _configs(cls, v: list[str]) -> list[str]:
        return check_names(v, CONFIGURATIONS, "configuration")

    @field_validator("metrics")
    @classmethod
    def _metrics(cls, v: list[str] | None) -> list[str] | None:
        if v is not None:
            bad = [m for m in v if m not in METRICS]
            if bad:
                raise ValueError(f"unknown metric(s) {bad}: allowed {sorted(METRICS)}")
        return v

    @field_validator("verdicts")
    @classmethod
    def _attributes(cls, v: dict[str, VerdictSpec]) -> dict[str, VerdictSpec]:
        bad = [a for a in v if a not in ATTRIBUTES]
        if bad:
            raise ValueError(f"unknown attribute(s) {bad}: allowed {list(ATTRIBUTES)}")
        return v

    @model_validator(mode="after")
    def _consistent(self) -> CampaignSpec:
        if self.reference not in self.configurations:
            raise ValueError(
                f"reference {self.reference!r} must be one of the configurations "
                f"{self.configurations}"
            )
        for label, sc in self.scenarios.items():
            for d in sc.drivers or []:
                if d not in self.drivers:
                    raise ValueError(
                        f"scenarios.{label}.drivers: unknown driver {d!r}: allowed "
                        f"{sorted(self.drivers)}"
                    )
            check_env_options({**self.env, **sc.env}, _FIXED_ENV, "campaign",
                              f"scenarios.{label}.env")  # fmt: skip
        for attr, vs in self.verdicts.items():
            if vs.scenario not in self.scenarios:
                raise ValueError(
                    f"verdicts.{attr}.scenario: unknown scenario {vs.scenario!r}: allowed "
                    f"{sorted(self.scenarios)}"
                )
        if isinstance(self.seeds, int) and self.seeds < 1:
            raise ValueError("seeds must be >= 1")
        return self

    @property
    def seed_list(self) -> list[int]:
        return list(range(self.seeds)) if isinstance(self.seeds, int) else list(self.seeds)

    def runs(self, code_version: str) -> list[RunKey]:
        """Every run of the campaign, in a deterministic order."""
        out = []
        for label, sc in self.scenarios.items():
            drivers = sc.drivers or list(self.drivers)
            for cfg, drv, seed in itertools.product(self.configurations, drivers, self.seed_list):
                out.append(RunKey(self.name, cfg, drv, label, int(seed), code_version))
        return out

    def env_options(self, key: RunKey) -> dict[str, Any]:
        sc = self.scenarios[key.scenario]
        return {
            **self.env,
            **sc.env,
            "configuration": key.configuration,
            "scenario": sc.scenario,
            "privileged_info": True,
        }


def check_names(values: list[str], allowed: tuple[str, ...], what: str) -> list[str]:
    """``values`` if each is in ``allowed`` and none repeats; else ValueError naming them."""
    bad = [v for v in values if v not in allowed]
    if bad:
        raise ValueError(f"unknown {what}(s) {bad}: allowed {list(allowed)}")
    if len(set(values)) != len(values):
        raise ValueError(f"{what}s must be distinct")
    return values


def check_env_options(
    options: dict[str, Any], fixed_keys: set[str], owner: str, where: str = ""
) -> None:
    """Env options must be LaneKeep options and must not set what ``owner`` sets itself."""
    prefix = f"{where}: " if where else ""
    fixed = fixed_keys & set(options)
    if fixed:
        raise ValueError(f"{prefix}{sorted(fixed)} are set by the {owner}, not in env options")
    unknown = set(options) - set(LaneKeepConfig.model_fields)
    if unknown:
        raise ValueError(
            f"{prefix}unknown env option(s) {sorted(unknown)}: allowed "
            f"{sorted(set(LaneKeepConfig.model_fields) - fixed_keys)}"
        )


def load_campaign(path: str | Path | None = None) -> CampaignSpec:
    """Load a campaign file (default: the shipped ``configs/campaigns/default.yaml``)."""
    p = Path(path) if path is not None else config_path("campaigns", "default.yaml")
    return validate_mapping(read_yaml(p), CampaignSpec, str(p))


def code_version() -> str:
    """Package version plus the git commit (and '+dirty') when run from a checkout."""
    root = Path(__file__).resolve().parent.parent
    try:
        sha = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "--short=12", "HEAD"],
            capture_output=True,
            text=True,
            timeout=5,
            check=True,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            timeout=5,
            check=True,
        ).stdout.strip()
        return f"{__version__}+g{sha}" + (".dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return __version__


__all__ = [
    "ATTRIBUTES",
    "CampaignSpec",
    "ConfigError",
    "DriverSpec",
    "ScenarioSpec",
    "VerdictSpec",
    "code_version",
    "load_campaign",
]
