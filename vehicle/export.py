"""An identified single track written as a complete vehicle file (``configs/vehicles`` format).

:func:`vehicle_yaml` takes the :class:`~aerohandling.vehicle.single_track.SingleTrackParams` an
identification found and a template vehicle: the identified quantities (steering ratio, axle
cornering stiffnesses, CG position, yaw inertia, relaxation length and peak friction where
identified) carry ``source: "identified from <data> (aerohandling identify, <date>)"``; every
other quantity is the template's, marked ``estimate: true`` with the note
``"template <name>: not identified"`` (the template's own provenance appended). The file loads
with :func:`~aerohandling.vehicle.params.load_vehicle`, drives in the lane-keeping env
(``vehicle=<path>``), and :meth:`SingleTrackParams.from_vehicle` of it gives back the identified
parameters (``saturation`` when a friction was identified, ``relaxation`` when a relaxation
length was).

What the vehicle file cannot hold is named in its header comment and not written: the
speed-dependent stiffness slopes, the steering play, and different front and rear peak
frictions (the file has one coefficient: the lower is written).
"""

from __future__ import annotations

import datetime as _dt
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

from aerohandling.core.config import validate_mapping
from aerohandling.core.files import atomic_write_text

from .params import DEFAULT_VEHICLE, VehicleParams, load_vehicle
from .single_track import SingleTrackParams

#: template quantities scaled by mass / template mass when the mass differs (sprung masses and
#: inertias scale with the car; the rest of the template is kept as it is)
MASS_SCALED = (
    ("chassis", "sprung_mass"),
    ("chassis", "roll_inertia"),
    ("chassis", "pitch_inertia"),
    ("chassis", "yaw_roll_product"),
    ("ride", "sprung_mass"),
    ("ride", "pitch_inertia"),
)


def _template(template: VehicleParams | str | Path) -> VehicleParams:
    if isinstance(template, VehicleParams):
        return template
    return load_vehicle(template)


def _provenance(q: dict[str, Any]) -> str:
    parts = [x for x in (q.get("source"), q.get("note")) if x]
    return "; ".join(parts)


def vehicle_yaml(
    p: SingleTrackParams,
    *,
    mass: float | None,
    template: VehicleParams | str | Path = DEFAULT_VEHICLE,
    name: str,
    source: str,
    date: str | None = None,
    estimated: Mapping[str, str] | None = None,
) -> str:
    """A complete vehicle YAML document of the identified single track ``p``.

    ``estimated``: fields of ``p`` the identification assumed rather than found (``"a"``,
    ``"k2"``, ``"steering_ratio"``, ``"relaxation_length"``), each with why (e.g. ``{"a":
    "default a/L = 0.42"}``): written with ``estimate: true`` and that note instead of the
    "identified from" source.

    ``mass`` (kg): the declared mass (the bundle sidecar's ``vehicle.mass_kg``) or None: the
    template's, marked an estimate. ``source``: the data the parameters come from (a file
    name; a string starting "identified from" is used as it is). ``date``: ISO date of the
    identification (default today, UTC). Raises ValueError (ConfigError) naming the field when
    the result is not a valid vehicle (e.g. a steering ratio outside (1, 40]).
    """
    tv = _template(template)
    tname = tv.name
    when = date or _dt.datetime.now(_dt.UTC).date().isoformat()
    ident = source if source.startswith("identified from") else (
        f"identified from {source} (aerohandling identify, {when})"
    )  # fmt: skip
    doc = tv.model_dump(mode="python")
    t_mass = tv.chassis.mass.value
    if mass is not None and not (isinstance(mass, (int, float)) and 0 < mass < math.inf):
        raise ValueError(f"mass must be a positive number of kg or None, got {mass!r}")

    # every template quantity: not identified
    for val in doc.values():
        if not isinstance(val, dict):
            continue
        qs = [val] if "value" in val else list(val.values())
        for q in qs:
            if isinstance(q, dict) and "value" in q:
                prov = _provenance(q)
                q["estimate"] = True
                q["note"] = f"template {tname}: not identified" + (f" ({prov})" if prov else "")
                q.pop("source", None)
    m = float(mass) if mass is not None else t_mass
    if mass is not None:
        doc["chassis"]["mass"] = {"value": m, "unit": "kg", "source": (
            f"declared: bundle sidecar vehicle.mass_kg ({source})")}  # fmt: skip
        if m != t_mass:
            for sec, key in MASS_SCALED:
                q = doc[sec][key]
                q["value"] = q["value"] * m / t_mass
                q["note"] = (
                    f"template {tname} scaled by the mass ratio {m:g}/{t_mass:g}: not identified"
                )
    else:
        doc["chassis"]["mass"]["note"] = (
            f"template {tname}: not identified (no vehicle.mass_kg declared); the identified "
            "stiffnesses and inertia are per unit mass times this mass"
        )

    assumed = dict(estimated or {})
    unknown = sorted(set(assumed) - {"a", "k2", "steering_ratio", "relaxation_length"})
    if unknown:
        raise ValueError(
            f"estimated: unknown field(s) {unknown}; allowed a, k2, steering_ratio, "
            "relaxation_length"
        )

    def put(sec: str, key: str, value: float, unit: str, field: str = "") -> None:
        if field in assumed:
            note = f"assumed, not identified: {assumed[field]}"
            doc[sec][key] = {"value": float(value), "unit": unit, "estimate": True, "note": note}
        else:
            doc[sec][key] = {"value": float(value), "unit": unit, "source": ident}

    put("steering", "ratio", p.steering_ratio, "rad/rad", "steering_ratio")
    put("tyres", "cornering_stiffness_front", p.cf * m, "N/rad")
    put("tyres", "cornering_stiffness_rear", p.cr * m, "N/rad")
    put("chassis", "cg_to_front_axle", p.a, "m", "a")
    put("chassis", "cg_to_rear_axle", p.b, "m", "a")
    put("ride", "cg_to_front_axle", p.a, "m", "a")  # the ride model's geometry is the chassis's
    put("ride", "cg_to_rear_axle", p.b, "m", "a")
    put("chassis", "yaw_inertia", p.k2 * m, "kg m^2", "k2")
    doc["aero"]["ref_point_x"] = {
        # reference point minus CG, forward + (params.AeroBody): the front axle is at +a,
        # the rear at -b, so mid-wheelbase is at (a - b)/2 = a - L/2
        "value": p.a - 0.5 * p.wheelbase, "unit": "m",
        "source": "derived: mid-wheelbase (a - b)/2 = a - L/2 of the identified geometry",
    }  # fmt: skip
    if p.relaxation_length > 0:
        put("tyres", "relaxation_length", p.relaxation_length, "m", "relaxation_length")
    header = [
        f"# Vehicle {name}: single track {ident}; other fields from template {tname}.",
        "# SI units, angles in rad, ISO 8855 axes (x forward, y left, z up).",
    ]
    mu_f, mu_r = p.mu_f, p.mu_r
    if math.isfinite(mu_f) or math.isfinite(mu_r):
        mu = min(mu_f, mu_r)
        note = None
        if mu_f != mu_r:
            note = f"identified mu_f {mu_f:.4g}, mu_r {mu_r:.4g}; one coefficient: the lower"
            header.append(f"# Not representable: {note}.")
        put("tyres", "friction_coefficient", mu, "1")
        if note:
            doc["tyres"]["friction_coefficient"]["note"] = note
        for key, val in (("shape_factor", p.mf_c), ("curvature_factor", p.mf_e)):
            doc["tyres"][key] = {
                "value": float(val), "unit": "1", "estimate": True,
                "note": "the Magic Formula shape the identification assumed (not fitted)",
            }  # fmt: skip
    if p.gravity != tv.gravity.value:
        doc["gravity"] = {"value": p.gravity, "unit": "m/s^2", "source": ident}
    dropped = [
        f"{k} = {getattr(p, k):.6g}"
        for k in ("cf_speed_slope", "cr_speed_slope", "steering_play")
        if getattr(p, k) != 0.0
    ]
    if dropped:
        header.append(
            "# Not representable in a vehicle file (not written): " + ", ".join(dropped) + "."
        )
    doc["name"] = name
    doc["description"] = f"single track {ident}; the rest from template {tname}"
    # provenance is a string, estimate a flag: drop the empty ones pydantic dumped
    for val in doc.values():
        if not isinstance(val, dict):
            continue
        qs = [val] if "value" in val else list(val.values())
        for q in qs:
            if isinstance(q, dict) and "value" in q:
                for k in ("source", "note"):
                    if q.get(k) is None:
                        q.pop(k, None)
                if not q.get("estimate"):
                    q.pop("estimate", None)
    validate_mapping(doc, VehicleParams, f"exported vehicle {name!r}")
    body = yaml.safe_dump(
        doc, sort_keys=False, width=1000, allow_unicode=True, default_flow_style=None
    )
    return "\n".join(header) + "\n" + body


def write_vehicle_yaml(path: str | Path, p: SingleTrackParams, **kwargs: Any) -> Path:
    """:func:`vehicle_yaml` written atomically to ``path``; returns the path."""
    return atomic_write_text(path, vehicle_yaml(p, **kwargs))
