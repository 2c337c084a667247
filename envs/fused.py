"""The fused lane-keeping step: aero, road, plant, observation and reward of N cars in one
compiled call.

Per car and step, in the order (and with the arithmetic) of the composed blocks it replaces,
so a fused run is bitwise equal to the block-by-block one (tests/data/lane_keep_reference.npz):

1. the clipped action and the steering input (closed loop: ``action * scale``; the weave and
   step-steer schedules of ``LaneKeepCore.steer_input``; random steer's multisine is computed
   in Python beforehand);
2. the wake fluctuation coefficients (shaping-filter output, then state update:
   ``aerohandling.aero_models.fluctuation._advance``), Dryden turbulence likewise, the gust of
   ``CrosswindGust.lateral_wind``, the wind rotated into the car frame, the admittance lag and
   the quasi-steady lateral coefficients (``LateralAero.step``), coefficients -> CG loads
   (``coefficients_to_cg_loads``);
3. the ISO 8608 road heights (``RoadProfile.heights``) and the lane curvature;
4. the plant step (``vehicle.plant``'s RK4 or exact-ZOH kernels), time and distance;
5. observation, reward, termination and truncation (``lane_keep._observe_reward``).

All per-car state lives in three flat buffers that the kernel gets whole (numba's call cost
grows with the number of arguments, ~0.1 us per array): ``F`` (float64 state; ``plant.x``,
``plant.y``, the aero and road state are C-contiguous views into it, so the Python objects
and the kernel share one copy), ``C`` (float64 constants) and ``I`` (int64: a header of
offsets, counters such as ``steps``, and the integer constants). Rare work stays in Python:
the kernel checks first whether a noise buffer needs refilling or a road window needs
extending and, if so, returns a flag before changing anything.
"""

from __future__ import annotations

import numba
import numpy as np

from aerohandling.vehicle import plant as pl
from aerohandling.vehicle.plant import _rk4_one, _zoh_one, derivatives

from .scenarios import STEP_STEER_RAMP, STEP_STEER_START

# status bits of a kernel call; the first four: nothing was changed, do the rare work and call
# again; the last two: the step ran, raise as the plant does
REFILL_WAKE, REFILL_TURB, ROAD_SHIFT, ROAD_BEHIND, BAD_INPUT, BAD_STATE = 1, 2, 4, 8, 16, 32

#: float64 state slabs in F, (name, shape given n and sizes)
STATE_FIELDS = (
    "x", "y", "u", "t", "s", "a", "steer", "rew", "coef", "loads", "wind", "lwy", "lwx",
    "wx", "wxn", "wnoise", "tx", "txn", "tnoise", "rz", "rs0",
)  # fmt: skip
CONST_FIELDS = (
    "p", "ad", "bd", "cc", "dd", "y0", "wphi", "wsq", "wval", "woff", "tphi", "tsq", "tval",
    "toff", "grid", "kappa", "k1", "k2", "ge", "k1e", "k2e", "prev", "weights", "lo", "hi",
    "sc",
)  # fmt: skip
INT_FIELDS = ("steps", "wk", "tk", "wptr", "widx", "wboff", "wblen", "tptr", "tidx", "tboff",
              "tblen")  # fmt: skip
INT_SCALARS = (
    "n", "nobs", "npv", "wns", "wnb", "wmm", "wnout", "wnblk", "tns", "tnb", "tmm", "tnout",
    "tnblk", "rw", "ngrid", "nge", "has_wake", "has_lat", "has_turb", "has_gust", "gust_cos",
    "lag", "sin2b", "has_road", "curved", "periodic", "open_loop", "zoh", "angle", "nsub",
    "limit", "schedule",
)  # fmt: skip
FLOAT_SCALARS = (
    "dt", "speed", "sdt", "scale", "rx", "rz", "sc0", "sc1", "sc2", "laga", "lag1", "xref",
    "uair", "sl0", "sl1", "sl2", "gv", "gstart", "gramp", "gzone", "rsp", "wb", "tol", "ttol",
    "lanel", "dtp", "wamp", "ww", "samp", "sper",
)  # fmt: skip

# header layout of I: state offsets, const offsets, int-field offsets, int scalars
_POS = {k: i for i, k in enumerate(STATE_FIELDS + CONST_FIELDS + INT_FIELDS + INT_SCALARS)}
(O_X, O_Y, O_U, O_T, O_S, O_A, O_STEER, O_REW, O_COEF, O_LOADS, O_WIND, O_LWY, O_LWX, O_WX,
 O_WXN, O_WNOISE, O_TX, O_TXN, O_TNOISE, O_RZ, O_RS0) = (_POS[k] for k in STATE_FIELDS)  # fmt: skip
(K_P, K_AD, K_BD, K_CC, K_DD, K_Y0, K_WPHI, K_WSQ, K_WVAL, K_WOFF, K_TPHI, K_TSQ, K_TVAL, K_TOFF,
 K_GRID, K_KAPPA, K_K1, K_K2, K_GE, K_K1E, K_K2E, K_PREV, K_WEIGHTS, K_LO, K_HI,
 K_SC) = (_POS[k] for k in CONST_FIELDS)  # fmt: skip
(J_STEPS, J_WK, J_TK, J_WPTR, J_WIDX, J_WBOFF, J_WBLEN, J_TPTR, J_TIDX, J_TBOFF,
 J_TBLEN) = (_POS[k] for k in INT_FIELDS)  # fmt: skip
(H_N, H_NOBS, H_NPV, H_WNS, H_WNB, H_WMM, H_WNOUT, H_WNBLK, H_TNS, H_TNB, H_TMM, H_TNOUT,
 H_TNBLK, H_RW, H_NGRID, H_NGE, H_HAS_WAKE, H_HAS_LAT, H_HAS_TURB, H_HAS_GUST, H_GUST_COS,
 H_LAG, H_SIN2B, H_HAS_ROAD, H_CURVED, H_PERIODIC, H_OPEN_LOOP, H_ZOH, H_ANGLE, H_NSUB,
 H_LIMIT, H_SCHEDULE) = (_POS[k] for k in INT_SCALARS)  # fmt: skip
N_HEADER = len(_POS)
CHUNKS = 64  # contiguous runs of cars the parallel kernel hands to its threads
(S_DT, S_SPEED, S_SDT, S_SCALE, S_RX, S_RZ, S_SC0, S_SC1, S_SC2, S_LAGA, S_LAG1, S_XREF, S_UAIR,
 S_SL0, S_SL1, S_SL2, S_GV, S_GSTART, S_GRAMP, S_GZONE, S_RSP, S_WB, S_TOL, S_TTOL, S_LANEL,
 S_DTP, S_WAMP, S_WW, S_SAMP, S_SPER) = range(30)  # fmt: skip
assert len(FLOAT_SCALARS) == S_SPER + 1
#: open-loop schedules the kernel computes (``schedule``; others: Python fills ``steer``)
WEAVE, STEP_STEER = 1, 2


def pack(arrays: dict[str, np.ndarray], names: tuple[str, ...], dtype: type) -> tuple[
    np.ndarray, dict[str, np.ndarray], list[int]
]:  # fmt: skip
    """One flat buffer holding ``arrays`` (each C-contiguous, in ``names`` order); returns the
    buffer, a view of the buffer per name (same shape as the array) and the offsets."""
    sizes = [int(np.asarray(arrays[k]).size) for k in names]
    buf = np.zeros(max(1, sum(sizes)), dtype=dtype)
    views, offsets, o = {}, [], 0
    for k, m in zip(names, sizes, strict=True):
        a = np.asarray(arrays[k], dtype=dtype)
        v = buf[o : o + m].reshape(a.shape)
        v[...] = a
        views[k] = v
        offsets.append(o)
        o += m
    return buf, views, offsets


@numba.njit(cache=True)
def _views(F, C, I):  # pragma: no cover - compiled
    n, nobs, npv = I[H_N], I[H_NOBS], I[H_NPV]
    wns, wnb, wmm, wnout, wnblk = I[H_WNS], I[H_WNB], I[H_WMM], I[H_WNOUT], I[H_WNBLK]
    tns, tnb, tmm, tnout, tnblk = I[H_TNS], I[H_TNB], I[H_TMM], I[H_TNOUT], I[H_TNBLK]
    rw, ngrid, nge = I[H_RW], I[H_NGRID], I[H_NGE]

    def f2(o, a, b):
        return F[I[o] : I[o] + a * b].reshape((a, b))

    def c2(o, a, b):
        return C[I[o] : I[o] + a * b].reshape((a, b))

    def f1(o, a):
        return F[I[o] : I[o] + a]

    def c1(o, a):
        return C[I[o] : I[o] + a]

    def i1(o, a):
        return I[I[o] : I[o] + a]

    st = (
        f2(O_X, n, pl.N_X), f2(O_Y, n, pl.N_Y), f2(O_U, n, pl.N_U), f1(O_T, n), f1(O_S, n),
        f1(O_A, n), f1(O_STEER, n), f1(O_REW, n), f2(O_COEF, n, 3), f2(O_LOADS, n, 5),
        f2(O_WIND, n, 2), f1(O_LWY, n), f1(O_LWX, n), f2(O_WX, wns, n), f2(O_WXN, wns, n),
        F[I[O_WNOISE] : I[O_WNOISE] + n * wnb * wns].reshape((n, wnb, wns)),
        f2(O_TX, tns, n), f2(O_TXN, tns, n),
        F[I[O_TNOISE] : I[O_TNOISE] + n * tnb * tns].reshape((n, tnb, tns)),
        f2(O_RZ, n, rw), f1(O_RS0, n),
    )  # fmt: skip
    co = (
        c2(K_P, n, pl.N_P), c2(K_AD, pl.N_X, pl.N_X), c2(K_BD, pl.N_X, pl.N_U),
        c2(K_CC, pl.N_Y, pl.N_X), c2(K_DD, pl.N_Y, pl.N_U), c1(K_Y0, pl.N_Y),
        c2(K_WPHI, wns, wmm), c2(K_WSQ, wns, wmm), c1(K_WVAL, I[I[J_WPTR] + wnout]),
        c1(K_WOFF, wnout), c2(K_TPHI, tns, tmm), c2(K_TSQ, tns, tmm),
        c1(K_TVAL, I[I[J_TPTR] + tnout]), c1(K_TOFF, tnout), c1(K_GRID, ngrid),
        c1(K_KAPPA, ngrid), c1(K_K1, ngrid), c1(K_K2, ngrid), c1(K_GE, nge), c1(K_K1E, nge),
        c1(K_K2E, nge), c1(K_PREV, npv), c1(K_WEIGHTS, 5), c1(K_LO, nobs), c1(K_HI, nobs),
        C[I[K_SC] : I[K_SC] + len(FLOAT_SCALARS)],
    )  # fmt: skip
    it = (
        i1(J_STEPS, n), i1(J_WPTR, wnout + 1), i1(J_WIDX, I[I[J_WPTR] + wnout]),
        i1(J_WBOFF, wnblk), i1(J_WBLEN, wnblk), i1(J_TPTR, tnout + 1),
        i1(J_TIDX, I[I[J_TPTR] + tnout]), i1(J_TBOFF, tnblk), i1(J_TBLEN, tnblk),
    )  # fmt: skip
    return st, co, it


@numba.njit(cache=True)
def precheck(F, C, I):  # pragma: no cover - compiled
    """Rare work the next step needs first (status bits; nothing is changed)."""
    st = 0
    if I[H_HAS_WAKE] and I[I[J_WK]] == I[H_WNB]:
        st |= REFILL_WAKE
    if I[H_HAS_TURB] and I[I[J_TK]] == I[H_TNB]:
        st |= REFILL_TURB
    if I[H_HAS_ROAD]:
        n, rw = I[H_N], I[H_RW]
        sp, wb = C[I[K_SC] + S_RSP], C[I[K_SC] + S_WB]
        for c in range(n):
            s, s0 = F[I[O_S] + c], F[I[O_RS0] + c]
            if (s - s0) / sp + 2 >= rw:
                st |= ROAD_SHIFT
            elif (s - wb - s0) / sp < 0:
                st |= ROAD_BEHIND
    return st


@numba.njit(cache=True)
def _filters(
    lo, hi, x, xn, noise, k, boff, blen, phi, sq, ptr, idx, val, off, out
):  # pragma: no cover
    """One step of a shaping-filter bank for cars lo..hi-1: ``out[car, ch]`` = offset + C x
    (then the state update), the arithmetic of ``fluctuation._advance`` for one step."""
    for ch in range(ptr.size - 1):
        base = off[ch]
        for i in range(lo, hi):
            out[i, ch] = base
        for p in range(ptr[ch], ptr[ch + 1]):
            v = val[p]
            jx = idx[p]
            for i in range(lo, hi):
                out[i, ch] += v * x[jx, i]
    for b in range(boff.size):
        o = boff[b]
        m = blen[b]
        for r in range(m):
            for i in range(lo, hi):
                xn[o + r, i] = 0.0
            for q in range(m):
                a = phi[o + r, q]
                w = sq[o + r, q]
                for i in range(lo, hi):
                    xn[o + r, i] += a * x[o + q, i] + w * noise[i, k, o + q]
    for j in range(x.shape[0]):
        for i in range(lo, hi):
            x[j, i] = xn[j, i]


@numba.njit(cache=True)
def _step_angle(t, amplitude, period):  # pragma: no cover - compiled
    """``scenarios.StepSteer.angle`` at one time ``t`` (s), the same arithmetic."""
    k = np.floor((t - STEP_STEER_START) / period)
    tau = t - STEP_STEER_START - k * period
    level = amplitude * (1.0 if k % 2 == 0 else -1.0)
    prev = 0.0 if k == 0 else -level
    out = prev + (level - prev) * min(max(tau / STEP_STEER_RAMP, 0.0), 1.0)
    return 0.0 if k < 0 else out


@numba.njit(cache=True)
def _ramp(v, cosine):  # pragma: no cover - compiled
    v = min(max(v, 0.0), 1.0)
    return 0.5 - 0.5 * np.cos(np.pi * v) if cosine else v


@numba.njit(cache=True)
def _inputs(lo, hi, action, st, co, it, fl, wk, tk):  # pragma: no cover - compiled
    """Plant inputs of cars lo..hi-1 for the coming step (steps 1-3 of the module
    docstring); False if one is not finite. The arrays are unpacked once per call, not per
    car (each unpacking costs reference counting)."""
    x, u, s, A, steer, coef, loads, wind, lwy, lwx = (
        st[0], st[2], st[4], st[5], st[6], st[8], st[9], st[10], st[11], st[12]
    )  # fmt: skip
    wx, wxn, wnoise, tx, txn, tnoise, z, s0 = (
        st[13],
        st[14],
        st[15],
        st[16],
        st[17],
        st[18],
        st[19],
        st[20],
    )
    wptr, widx, wboff, wblen, tptr, tidx, tboff, tblen = (
        it[1],
        it[2],
        it[3],
        it[4],
        it[5],
        it[6],
        it[7],
        it[8],
    )
    wphi, wsq, wval, woff, tphi, tsq, tval, toff = (
        co[6],
        co[7],
        co[8],
        co[9],
        co[10],
        co[11],
        co[12],
        co[13],
    )
    grid, kappa = co[14], co[15]
    sc = co[25]
    # the filter banks first, over the range with the cars innermost (as
    # fluctuation._advance: the loops vectorise): wake -> coef, turbulence -> wind
    if fl[H_HAS_WAKE]:
        _filters(lo, hi, wx, wxn, wnoise, wk, wboff, wblen, wphi, wsq, wptr, widx, wval, woff,
                 coef)  # fmt: skip
    if fl[H_HAS_LAT] and fl[H_HAS_TURB]:
        _filters(lo, hi, tx, txn, tnoise, tk, tboff, tblen, tphi, tsq, tptr, tidx, tval, toff,
                 wind)  # fmt: skip
    t, dt = st[3], sc[S_DT]
    finite = True
    for c in range(lo, hi):
        a = action[c, 0]
        a = min(max(a, -1.0), 1.0)
        A[c] = a
        if fl[H_SCHEDULE] == WEAVE:  # as LaneKeepCore.steer_input
            ww = sc[S_WW]
            rate = sc[S_WAMP] * (np.sin(ww * (t[c] + dt)) - np.sin(ww * t[c]))
            steer[c] = rate / dt
        elif fl[H_SCHEDULE] == STEP_STEER:
            amp, per = sc[S_SAMP], sc[S_SPER]
            steer[c] = (_step_angle(t[c] + dt, amp, per) - _step_angle(t[c], amp, per)) / dt
        elif not fl[H_OPEN_LOOP]:
            steer[c] = a * sc[S_SCALE]
        u[c, pl.U_STEER] = steer[c]
        if not fl[H_HAS_WAKE]:
            for ch in range(3):
                coef[c, ch] = 0.0
        if fl[H_HAS_LAT]:
            if fl[H_HAS_TURB] or fl[H_HAS_GUST]:
                w0 = 0.0
                w1 = 0.0
                if fl[H_HAS_TURB]:
                    w0 += wind[c, 0]
                    w1 += wind[c, 1]
                if fl[H_HAS_GUST]:
                    cos_ = fl[H_GUST_COS]
                    start, ramp, zone = sc[S_GSTART], sc[S_GRAMP], sc[S_GZONE]
                    up = _ramp((s[c] - start) / ramp, cos_)
                    down = _ramp((s[c] - start - ramp - zone) / ramp, cos_)
                    w1 += sc[S_GV] * (up - down)
                wind[c, 0] = w0
                wind[c, 1] = w1
                psi = x[c, pl.PSI]
                cp, sp = np.cos(psi), np.sin(psi)
                wxc = cp * w0 + sp * w1
                wyc = -sp * w0 + cp * w1
            else:
                wxc = 0.0
                wyc = 0.0
            if fl[H_LAG]:
                lwy[c] = sc[S_LAGA] * lwy[c] + sc[S_LAG1] * wyc
                lwx[c] = sc[S_LAGA] * lwx[c] + sc[S_LAG1] * wxc
            else:
                lwy[c] = wyc
                lwx[c] = wxc
            uair = sc[S_UAIR]
            v_rel = x[c, pl.VY] + sc[S_XREF] * x[c, pl.R] - lwy[c]
            u_rel = uair - lwx[c]
            beta = np.arctan2(-v_rel, u_rel)
            q = np.hypot(u_rel, v_rel) / uair
            g = 0.5 * np.sin(2 * beta) if fl[H_SIN2B] else beta
            q2 = q * q
            coef[c, 0] += g * sc[S_SL0] * q2
            coef[c, 1] += g * sc[S_SL1] * q2
            coef[c, 2] += g * sc[S_SL2] * q2
        f0 = coef[c, 0] * sc[S_SC0]
        f1 = coef[c, 1] * sc[S_SC1]
        f2 = coef[c, 2] * sc[S_SC2]
        loads[c, 0] = f0
        loads[c, 1] = f1 + sc[S_RX] * f0
        loads[c, 2] = f2 - sc[S_RZ] * f0
        u[c, pl.U_FY] = loads[c, 0]
        u[c, pl.U_MZ] = loads[c, 1]
        u[c, pl.U_MX] = loads[c, 2]
        if fl[H_HAS_ROAD]:
            sp_ = sc[S_RSP]
            for j in range(2):
                pos = s[c] if j == 0 else s[c] - sc[S_WB]
                idx = (pos - s0[c]) / sp_
                i0 = np.int64(np.floor(idx))
                frac = idx - i0
                u[c, pl.U_ZF0 + j] = z[c, i0] * (1.0 - frac) + z[c, i0 + 1] * frac
        if fl[H_CURVED]:
            sk = np.mod(s[c], sc[S_LANEL]) if fl[H_PERIODIC] else s[c]
            u[c, pl.U_KAPPA] = np.interp(sk, grid, kappa)
        ok = True
        for i in range(pl.N_U):
            if not np.isfinite(u[c, i]):
                ok = False
        finite &= ok
    return finite


@numba.njit(cache=True)
def _advance(lo, hi, st, co, it, fl, obs, flags):  # pragma: no cover - compiled
    """Plant step, clock, observation, reward and flags of cars lo..hi-1 (steps 4-5); False
    if a state is not finite."""
    x, y, u, t, s, A, rew = st[0], st[1], st[2], st[3], st[4], st[5], st[7]
    p, ad, bd, cc, dd, y0 = co[0], co[1], co[2], co[3], co[4], co[5]
    grid0, k1_, k2_, ge, k1e, k2e, prev, w, olo, ohi = (
        co[14], co[16], co[17], co[18], co[19], co[20], co[21], co[22], co[23], co[24]
    )  # fmt: skip
    sc = co[25]
    steps = it[0]
    k1, k2, k3, k4 = np.empty(pl.N_X), np.empty(pl.N_X), np.empty(pl.N_X), np.empty(pl.N_X)
    xt, xn = np.empty(pl.N_X), np.empty(pl.N_X)
    finite = True
    for c in range(lo, hi):
        if fl[H_ZOH]:
            if fl[H_ANGLE]:
                x[c, pl.WSW] = u[c, pl.U_STEER]
            _zoh_one(x[c], u[c], ad, bd, cc, dd, y0, xn, y[c])
        else:
            _rk4_one(x[c], u[c], p[c], sc[S_DTP], fl[H_NSUB], k1, k2, k3, k4, xt, y[c])
            derivatives(x[c], u[c], p[c], k1, y[c])
        t[c] += sc[S_DT]
        s[c] += sc[S_SDT]
        steps[c] += 1
        # observation (as lane_keep._observe_reward, float32 rounding included)
        yy, psi, r = x[c, pl.Y], x[c, pl.PSI], x[c, pl.R]
        obs[c, 0] = yy
        obs[c, 1] = psi
        obs[c, 2] = r
        obs[c, 3] = y[c, pl.O_AY]
        obs[c, 4] = x[c, pl.TSW]
        obs[c, 5] = y[c, pl.O_TSW]
        obs[c, 6] = sc[S_SPEED]
        sk = s[c]
        grid, tk1, tk2 = grid0, k1_, k2_
        here1 = 0.0
        here2 = 0.0
        if fl[H_CURVED]:
            if fl[H_PERIODIC]:
                grid, tk1, tk2 = ge, k1e, k2e
                sk = np.mod(sk, sc[S_LANEL])
            here2 = np.interp(sk, grid, tk2)
            here1 = np.interp(sk, grid, tk1)
        for k in range(prev.size):
            ahead = 0.0
            if fl[H_CURVED]:
                ahead = np.interp(sk + prev[k], grid, tk2) - here2 - prev[k] * here1
            obs[c, 7 + k] = -yy - psi * prev[k] + ahead
        for i in range(obs.shape[1]):
            v = obs[c, i]
            if not np.isfinite(v):
                v = 0.0
            obs[c, i] = min(max(v, olo[i]), ohi[i])
        tol = sc[S_TOL]
        t_sw = y[c, pl.O_TSW]
        a = A[c]
        rew[c] = (
            w[0] - w[1] * (yy / tol) ** 2 - w[2] * (psi / 0.05) ** 2
            - w[3] * (t_sw / 5.0) ** 2 - w[4] * a * a
        )  # fmt: skip
        ok = True
        for i in range(x.shape[1]):
            if not np.isfinite(x[c, i]):
                ok = False
        term = (abs(yy) > sc[S_TTOL]) or (abs(r) > 1.5) or (abs(y[c, pl.O_BETA]) > 0.3) or not ok
        flags[0, c] = term
        limit = fl[H_LIMIT]
        flags[1, c] = (limit > 0) and (steps[c] >= limit) and not term
        finite &= ok
    return finite


@numba.njit(cache=True)
def step_serial(F, C, I, obs, flags, action):  # pragma: no cover - compiled
    """One step of every car (serial); returns the status bits (0: done)."""
    status = precheck(F, C, I)
    if status:
        return status
    st, co, it = _views(F, C, I)
    n = I[H_N]
    wk, tk = I[I[J_WK]], I[I[J_TK]]
    fl = I  # the flags are read from the header (absolute indices)
    ok = _inputs(0, n, action, st, co, it, fl, wk, tk)
    if I[H_HAS_WAKE]:
        I[I[J_WK]] += 1
    if I[H_HAS_TURB]:
        I[I[J_TK]] += 1
    if not ok:
        return BAD_INPUT
    return 0 if _advance(0, n, st, co, it, fl, obs, flags) else BAD_STATE


@numba.njit(cache=True, parallel=True)
def step_parallel(F, C, I, obs, flags, action):  # pragma: no cover - compiled
    """:func:`step_serial` with the cars spread over threads, bitwise the same. One parallel
    region per step (each costs a fork and a join): a run of cars takes its inputs and then its
    plant step, so on a non-finite input the other runs have stepped (serial: none has)."""
    status = precheck(F, C, I)
    if status:
        return status
    st, co, it = _views(F, C, I)
    n = I[H_N]
    wk, tk = I[I[J_WK]], I[I[J_TK]]
    fl = I
    chunks = min(n, CHUNKS)
    bad = np.zeros(chunks, dtype=np.int64)
    for j in numba.prange(chunks):
        lo, hi = j * n // chunks, (j + 1) * n // chunks
        if not _inputs(lo, hi, action, st, co, it, fl, wk, tk):
            bad[j] = BAD_INPUT
        elif not _advance(lo, hi, st, co, it, fl, obs, flags):
            bad[j] = BAD_STATE
    if I[H_HAS_WAKE]:
        I[I[J_WK]] += 1
    if I[H_HAS_TURB]:
        I[I[J_TK]] += 1
    if (bad == BAD_INPUT).any():
        return BAD_INPUT
    return BAD_STATE if bad.any() else 0
