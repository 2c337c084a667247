"""Linear time-invariant systems as first-class objects (python-control style).

A :class:`StateSpace` holds continuous-time matrices with named states, inputs and outputs,
and delegates numerics to scipy: frequency responses, modal analysis, steady state, and exact
zero-order-hold discretisation by the matrix exponential. :meth:`StateSpace.to_scipy` and
:meth:`StateSpace.to_control` hand it to ``scipy.signal`` and python-control (the optional
extra ``control``), continuous or ZOH-discretised.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from scipy.linalg import expm

if TYPE_CHECKING:
    import control
    from scipy import signal


def zoh(A: np.ndarray, B: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretisation of x' = A x + B u, u held over ``dt`` (s).

    ``A`` (n, n), ``B`` (n, m); returns (Ad (n, n), Bd (n, m)), x+ = Ad x + Bd u, from
    expm([[A, B], [0, 0]] dt). An affine term c is an input column held at 1. The one
    discretiser of the plant, the MPC prediction model and the human drivers' neuromuscular
    filter.
    """
    n, m = B.shape
    big = np.zeros((n + m, n + m))
    big[:n, :n] = A
    big[:n, n:] = B
    e = expm(big * dt)
    return e[:n, :n].copy(), e[:n, n:].copy()


@dataclass(frozen=True)
class Mode:
    """One eigenvalue pair of a linear system."""

    eigenvalue: complex
    frequency_hz: float  # undamped natural frequency |lambda| / 2 pi
    damping_ratio: float  # -Re(lambda) / |lambda|
    dominant_state: str


@dataclass(frozen=True)
class StateSpace:
    """x' = A x + B u, y = C x + D u (continuous time, SI units)."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    states: tuple[str, ...] = field(default=())
    inputs: tuple[str, ...] = field(default=())
    outputs: tuple[str, ...] = field(default=())

    def __post_init__(self) -> None:
        n, m, p = self.A.shape[0], self.B.shape[1], self.C.shape[0]
        if self.A.shape != (n, n) or self.B.shape != (n, m):
            raise ValueError(f"inconsistent A {self.A.shape} / B {self.B.shape}")
        if self.C.shape != (p, n) or self.D.shape != (p, m):
            raise ValueError(f"inconsistent C {self.C.shape} / D {self.D.shape}")
        for name, labels, size in (
            ("states", self.states, n),
            ("inputs", self.inputs, m),
            ("outputs", self.outputs, p),
        ):
            if labels and len(labels) != size:
                raise ValueError(f"{len(labels)} {name} names for {size} {name}")

    # -- indexing helpers -------------------------------------------------------------------
    def _index(self, labels: Sequence[str], key: int | str, what: str) -> int:
        if isinstance(key, str):
            try:
                return list(labels).index(key)
            except ValueError:
                raise KeyError(f"unknown {what} '{key}': allowed {list(labels)}") from None
        return int(key)

    def input_index(self, key: int | str) -> int:
        return self._index(self.inputs, key, "input")

    def output_index(self, key: int | str) -> int:
        return self._index(self.outputs, key, "output")

    def state_index(self, key: int | str) -> int:
        return self._index(self.states, key, "state")

    # -- analysis -----------------------------------------------------------------------------
    def poles(self) -> np.ndarray:
        return np.linalg.eigvals(self.A)

    def modes(self) -> list[Mode]:
        """Oscillatory and real modes, sorted by frequency; one entry per conjugate pair."""
        w, v = np.linalg.eig(self.A)
        out: list[Mode] = []
        for lam, vec in zip(w, v.T, strict=True):
            if lam.imag < -1e-12:
                continue
            mag = abs(lam)
            zeta = -lam.real / mag if mag > 0 else 1.0
            dom = int(np.argmax(np.abs(vec)))
            out.append(
                Mode(
                    complex(lam),
                    mag / (2 * np.pi),
                    float(zeta),
                    self.states[dom] if self.states else str(dom),
                )
            )
        return sorted(out, key=lambda m: m.frequency_hz)

    def frequency_response(
        self,
        f_hz: np.ndarray | float,
        inp: int | str = 0,
        out: int | str = 0,
        dt: float | None = None,
    ) -> np.ndarray:
        """Complex response y/u at frequencies ``f_hz`` (Hz); shape of ``f_hz``.

        C (s I - A)^-1 B + D at s = j 2 pi f; with ``dt`` (s), that of the ZOH-discretised
        system (:meth:`discretize`) at z = exp(j 2 pi f dt).
        """
        f = np.atleast_1d(np.asarray(f_hz, dtype=float))
        i, o = self.input_index(inp), self.output_index(out)
        A, B = self._matrices(dt)
        eye = np.eye(A.shape[0])
        s = 2j * np.pi * f if dt is None else np.exp(2j * np.pi * f * dt)
        b, c, d = B[:, i], self.C[o, :], self.D[o, i]
        h = np.array([c @ np.linalg.solve(sk * eye - A, b) + d for sk in s])
        return h.reshape(np.shape(f_hz)) if np.ndim(f_hz) else h[0]

    def dc_gain(self) -> np.ndarray:
        """Steady-state gain matrix -C A^-1 B + D (requires A invertible)."""
        return self.D - self.C @ np.linalg.solve(self.A, self.B)

    def steady_state(self, u: np.ndarray) -> np.ndarray:
        """State x with A x + B u = 0."""
        return -np.linalg.solve(self.A, self.B @ np.asarray(u, dtype=float))

    def discretize(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """Exact zero-order-hold discretisation over ``dt`` (s): see :func:`zoh`."""
        return zoh(self.A, self.B, dt)

    def sub(self, inputs: Sequence[int | str], outputs: Sequence[int | str]) -> StateSpace:
        """The subsystem from selected inputs to selected outputs."""
        ii = [self.input_index(k) for k in inputs]
        oo = [self.output_index(k) for k in outputs]
        return StateSpace(
            self.A,
            self.B[:, ii],
            self.C[oo, :],
            self.D[np.ix_(oo, ii)],
            self.states,
            tuple(self.inputs[k] for k in ii) if self.inputs else (),
            tuple(self.outputs[k] for k in oo) if self.outputs else (),
        )

    def with_state_outputs(self, states: Sequence[int | str]) -> StateSpace:
        """The system with the given states appended as outputs (y = x_i, no feedthrough),
        named after them: e.g. the yaw rate ``r`` (rad/s), which the plant's outputs lack."""
        ii = [self.state_index(k) for k in states]
        n, m = self.A.shape[0], self.B.shape[1]
        names = tuple(self.states[i] if self.states else f"x{i}" for i in ii)
        return StateSpace(
            self.A,
            self.B,
            np.vstack([self.C, np.eye(n)[ii]]),
            np.vstack([self.D, np.zeros((len(ii), m))]),
            self.states,
            self.inputs,
            self.outputs + names if self.outputs else (),
        )

    def state_as_input(self, state: int | str, drop: Sequence[int | str] = ()) -> StateSpace:
        """The system with ``state`` imposed from outside: its column of A becomes the B
        column of a new last input named after it (its column of C a D column), and
        ``state`` and the states in ``drop`` leave the state vector.

        For an integrator chain such as the plant's angle interface (theta_sw' = u, a rate
        command): ``state_as_input("theta_sw", drop=("omega_sw", "y", "psi"))`` is the system
        from the steering-wheel angle (rad), with a finite :meth:`dc_gain` (the lane states
        y, psi are integrators nothing else reads). Raises ValueError if a kept state or an
        output reads a dropped one (select outputs with :meth:`sub` first).
        """
        held = self.state_index(state)
        gone = {held, *(self.state_index(k) for k in drop)}
        keep = [i for i in range(self.A.shape[0]) if i not in gone]
        label = self.states[held] if self.states else f"x{held}"

        def name(i: int) -> str:
            return repr(self.states[i]) if self.states else f"state {i}"

        for j in sorted(gone - {held}):
            rows = np.flatnonzero(self.A[keep, j])
            if rows.size:
                raise ValueError(
                    f"cannot drop {name(j)}: state {name(keep[rows[0]])} depends on it"
                )
            outs = np.flatnonzero(self.C[:, j])
            if outs.size:
                o = self.outputs[outs[0]] if self.outputs else str(outs[0])
                raise ValueError(
                    f"cannot drop {name(j)}: output '{o}' reads it; select outputs with sub()"
                )
        return StateSpace(
            self.A[np.ix_(keep, keep)],
            np.hstack([self.B[keep], self.A[keep, held][:, None]]),
            self.C[:, keep],
            np.hstack([self.D, self.C[:, [held]]]),
            tuple(self.states[i] for i in keep) if self.states else (),
            self.inputs + (label,) if self.inputs else (),
            self.outputs,
        )

    # -- other libraries ------------------------------------------------------------------------
    def _matrices(self, dt: float | None) -> tuple[np.ndarray, np.ndarray]:
        if dt is None:
            return self.A, self.B
        if not (np.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be a positive sample time in s, got {dt!r}")
        return self.discretize(dt)

    def to_scipy(self, dt: float | None = None) -> signal.StateSpace:
        """This system as a ``scipy.signal.StateSpace``: continuous time, or with ``dt`` (s)
        the exact ZOH discretisation (:func:`zoh`) with that sample time. scipy keeps no
        names; its ``freqresp``/``dfreqresp`` go through a transfer function (SISO only, and
        ill-conditioned for many states: prefer :meth:`frequency_response`)."""
        from scipy import signal

        A, B = self._matrices(dt)
        if dt is None:
            return signal.StateSpace(A, B, self.C, self.D)
        return signal.StateSpace(A, B, self.C, self.D, dt=float(dt))

    def to_control(self, dt: float | None = None, name: str | None = None) -> control.StateSpace:
        """This system as a python-control ``StateSpace`` carrying the state, input and
        output names: continuous time, or with ``dt`` (s) the exact ZOH discretisation
        (:func:`zoh`, the same matrices as ``to_scipy(dt)``). Needs the optional extra
        ``control`` (``pip install 'aerohandling[control]'``)."""
        try:
            import control
        except ImportError as e:
            raise ImportError(
                "StateSpace.to_control needs python-control, which is not installed: "
                "pip install 'aerohandling[control]' (or pip install control)"
            ) from e
        A, B = self._matrices(dt)
        labels = {
            key: list(val)
            for key, val in (
                ("states", self.states),
                ("inputs", self.inputs),
                ("outputs", self.outputs),
            )
            if val
        }
        if name is not None:
            labels["name"] = name
        return control.ss(A, B, self.C, self.D, 0 if dt is None else float(dt), **labels)
