"""Linear time-invariant systems as first-class objects (python-control style).

A :class:`StateSpace` holds continuous-time matrices with named states, inputs and outputs,
and delegates numerics to scipy: frequency responses, modal analysis, steady state, and exact
zero-order-hold discretisation by the matrix exponential.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import expm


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
        self, f_hz: np.ndarray | float, inp: int | str = 0, out: int | str = 0
    ) -> np.ndarray:
        """Complex response y/u at frequencies ``f_hz`` (Hz); shape of ``f_hz``."""
        f = np.atleast_1d(np.asarray(f_hz, dtype=float))
        i, o = self.input_index(inp), self.output_index(out)
        n = self.A.shape[0]
        eye = np.eye(n)
        b, c, d = self.B[:, i], self.C[o, :], self.D[o, i]
        h = np.array([c @ np.linalg.solve(2j * np.pi * fk * eye - self.A, b) + d for fk in f])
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
