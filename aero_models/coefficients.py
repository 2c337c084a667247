"""Lateral aerodynamic coefficients <-> loads (ISO 8855 vehicle axes, SI units).

Axes: x forward, y left, z up. CY side force positive to the left; CMZ yawing moment positive
nose-left; CMX rolling moment positive right-side-down (right-hand rule about x). Coefficients
are about the aero reference point (ground plane, mid-wheelbase, centreline)::

    Fy = q A CY,   Mz = q A L CMZ,   Mx = q A L CMX,   q = 0.5 rho U^2

with A the frontal area and L the overall vehicle length (as the seed's Eq. (2) for CMY).
Arrays are shaped (..., 3): [CY, CMZ, CMX] <-> [Fy (N), Mz (N m), Mx (N m)].

This module is the one home of q (:func:`dynamic_pressure`), of q A and q A L
(:func:`load_scales`) and of the rigid-body transfer from the reference point to the CG
(:func:`loads_about_cg`, :func:`longitudinal_loads_about_cg`); the environments' per-step
loads use them through :func:`coefficients_to_cg_loads`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

#: Air density used when none is given, kg/m^3 (FORMAT.md example body, ISA sea level ~1.2).
RHO_AIR = 1.2


def dynamic_pressure(U: Any, rho: float = RHO_AIR) -> Any:
    """q = 0.5 rho U^2 (Pa); U in m/s, a number or any shape of array.

    A number stays a number (``U**2``, the arithmetic the environment and the transient
    coupling have always used, kept bit for bit); anything else becomes a float array.
    """
    if not isinstance(U, (int, float)):
        U = np.asarray(U, dtype=float)
    return 0.5 * rho * U**2


def load_scales(U: Any, rho: float, A: float, L: float) -> tuple[Any, Any]:
    """(q A, q A L): the force (N) and moment (N m) of a unit coefficient.

    ``U`` (m/s) a number or an array, ``rho`` kg/m^3, ``A`` frontal area m^2, ``L`` the
    reference length m; the results have the shape of ``U``.
    """
    qa = dynamic_pressure(U, rho) * A
    return qa, qa * L


def lateral_scales(U: Any, rho: float, A: float, L: float) -> np.ndarray:
    """[q A, q A L, q A L] (..., 3): [Fy, Mz, Mx] per unit [CY, CMZ, CMX] (N, N m, N m).

    Computed once per airspeed, it is the ``scales`` of :func:`coefficients_to_cg_loads`.
    """
    qa, qal = load_scales(U, rho, A, L)
    return np.stack(np.broadcast_arrays(qa, qal, qal), axis=-1)


def coefficients_to_loads(
    C: Any, U: Any, rho: float, A: float, L: float, out: np.ndarray | None = None
) -> np.ndarray:
    """[CY, CMZ, CMX] (..., 3) -> [Fy, Mz, Mx] (..., 3) in N, N m, N m.

    ``U`` (m/s) is a scalar or broadcasts against ``C[..., 0]`` (e.g. (N,) per car); ``out``
    (..., 3), if given, receives the result.
    """
    C = np.asarray(C, dtype=float)
    return np.multiply(C, lateral_scales(U, rho, A, L), out=out)


def loads_to_coefficients(loads: Any, U: Any, rho: float, A: float, L: float) -> np.ndarray:
    """Inverse of :func:`coefficients_to_loads`: [Fy, Mz, Mx] (..., 3) -> [CY, CMZ, CMX]."""
    loads = np.asarray(loads, dtype=float)
    return loads / lateral_scales(U, rho, A, L)


def loads_about_cg(
    loads: Any, x_ref: float, z_ref: float, out: np.ndarray | None = None
) -> np.ndarray:
    """Move [Fy, Mz, Mx] (..., 3; N, N m, N m) from the aero reference point to the CG.

    ``x_ref``, ``z_ref``: position of the reference point relative to the CG (m, x forward,
    z up; the ground-plane reference point has z_ref = -h_cg). With r = (x_ref, 0, z_ref) and
    F = (0, Fy, 0): M_cg = M_ref + r x F, i.e. Mz_cg = Mz + x_ref Fy, Mx_cg = Mx - z_ref Fy.
    ``out`` (..., 3), if given, receives the result and may be ``loads`` itself.
    """
    loads = np.asarray(loads, dtype=float)
    if out is None:
        out = np.empty_like(loads)
    fy = loads[..., 0]
    np.add(loads[..., 1], x_ref * fy, out=out[..., 1])
    np.subtract(loads[..., 2], z_ref * fy, out=out[..., 2])
    out[..., 0] = fy
    return out


def longitudinal_loads_about_cg(loads: Any, x_ref: float, z_ref: float) -> np.ndarray:
    """Move [Fx, Fz, My] (..., 3; N, N, N m; ISO My nose down) from the aero reference
    point to the CG: the other half of M_cg = M_ref + r x F (see :func:`loads_about_cg` for
    ``x_ref``, ``z_ref``), My_cg = My + z_ref Fx - x_ref Fz; the forces are unchanged."""
    loads = np.asarray(loads, dtype=float)
    fx, fz = loads[..., 0], loads[..., 1]
    return np.stack([fx, fz, loads[..., 2] + z_ref * fx - x_ref * fz], axis=-1)


def coefficients_to_cg_loads(
    C: np.ndarray, scales: np.ndarray, x_ref: float, z_ref: float, out: np.ndarray
) -> np.ndarray:
    """[CY, CMZ, CMX] about the reference point -> [Fy, Mz, Mx] about the CG into ``out``.

    The streaming form of :func:`coefficients_to_loads` then :func:`loads_about_cg` (bit for
    bit the same): ``scales`` from :func:`lateral_scales` at the airspeed, ``C`` and ``out``
    (..., 3), ``out`` written in place and returned.
    """
    np.multiply(C, scales, out=out)
    return loads_about_cg(out, x_ref, z_ref, out=out)


def strouhal(f: Any, U: float, A: float) -> np.ndarray:
    """St = f sqrt(A) / U (f in Hz, U in m/s, A in m^2)."""
    return np.asarray(f, dtype=float) * np.sqrt(A) / U


def frequency(st: Any, U: float, A: float) -> np.ndarray:
    """f = St U / sqrt(A) in Hz."""
    return np.asarray(st, dtype=float) * U / np.sqrt(A)
