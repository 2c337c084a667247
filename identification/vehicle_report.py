"""Figures of the vehicle-test report (one joint problem, one panel per output)."""

from __future__ import annotations

import numpy as np

from .core import LoopResult
from .protocols import Figure
from .report import ACF_LAGS
from .stats import pooled_acf, pooled_psd


def figures(session, result: LoopResult) -> list[Figure]:
    from aerohandling.core.report import figure, new_figure

    from .vehicle_plant import UNITS

    pr = session.problem
    d = session.data
    ch = pr.channel
    base, fin = result.base[ch], result.final[ch]
    outs = pr.outputs
    figs: list[Figure] = []
    pb = pr.full_prediction(base)
    pf = pr.full_prediction(fin)
    fig = new_figure(10, 2.8 * len(outs) + 0.6)
    axes = fig.subplots(len(outs), 1, squeeze=False)
    for j, (k, c) in enumerate(pr.segs):
        ax = axes[outs.index(c)][0]
        run = d.runs[k]
        first = k == 0
        sl = slice(None, None, max(1, run.t.size // 2000))  # <= ~2000 points a line
        ax.plot(run.t[sl], run.sig[c][sl], color="0.5", lw=0.8, label="measured" if first else None)
        ax.plot(
            run.t[sl], pb[j][sl], "r--", lw=0.9, label="single_track (free run)" if first else None
        )
        ax.plot(run.t[sl], pf[j][sl], "b-", lw=0.9, label="final (free run)" if first else None)
        ax.axvline(run.t[run.n_est], color="k", ls=":", lw=0.8)
        ax.set_ylabel(f"{c} [{UNITS[c]}]")
        ax.set_xlabel("t [s]")
        ax.legend(fontsize=7, loc="upper right")
    figs.append(
        (
            "Free-run fits (held-out tail right of the dotted line)",
            figure(
                fig,
                "Measured and free-run simulated "
                + ", ".join(f"{c} in {UNITS[c]}" for c in outs)
                + " against time in s; the last 30 % of every run (right of the dotted line) "
                "was not fitted",
            ),
        )
    )

    fig = new_figure(10, 3.6)
    axes = fig.subplots(1, len(outs), squeeze=False)
    for i, c in enumerate(outs):
        ax = axes[0][i]
        for name, f_, col in (("baseline", base, "r"), ("final", fin, "b")):
            w = pr.split(f_.white)[c]
            n = sum(x.size for x in w)
            ax.plot(
                np.arange(1, ACF_LAGS + 1) / d.fs,
                pooled_acf(w, ACF_LAGS),
                col + "o-",
                ms=3,
                label=name,
            )
            ax.axhline(2.576 / np.sqrt(n), color="k", ls=":")
            ax.axhline(-2.576 / np.sqrt(n), color="k", ls=":")
        ax.set_title(f"{c}: whitened residual ACF (99 % bounds)", fontsize=10)
        ax.set_xlabel("lag [s]")
        ax.set_ylabel("autocorrelation [-]")
        ax.legend(fontsize=7)
    figs.append(
        (
            "Residual autocorrelation",
            figure(
                fig,
                "Autocorrelation of the whitened residuals of each output against lag in s, "
                "baseline and final, 99 % bounds",
            ),
        )
    )

    fig = new_figure(10, 3.6)
    axes = fig.subplots(1, len(outs), squeeze=False)
    for i, c in enumerate(outs):
        ax = axes[0][i]
        for name, f_, col in (("baseline", base, "r"), ("final", fin, "b")):
            fq, ps, _ = pooled_psd(pr.split(f_.residual)[c], d.fs, 256)
            ax.semilogy(fq, ps, col, lw=0.8, label=name + " residual")
        ax.semilogy(fq, fin.noise.psd(fq, c), "k--", lw=1, label="noise model")
        ax.set_title(f"{c}: residual PSD", fontsize=10)
        ax.set_xlabel("f [Hz]")
        ax.set_ylabel(f"PSD [({UNITS[c]})\u00b2/Hz]")
        ax.legend(fontsize=7)
    figs.append(
        (
            "Residual PSD",
            figure(
                fig,
                "Power spectral density of the residuals of the baseline and final model "
                "and of the fixed noise model against frequency in Hz",
            ),
        )
    )

    dg = result.base_diag[ch].arrays
    bins = [(c, dg[f"{c}.ay_bins"]) for c in outs if f"{c}.ay_bins" in dg]
    if bins:
        fig = new_figure(6, 4)
        ax = fig.add_subplot(111)
        for c, b in bins:
            e = np.asarray(b["edges"])
            ax.plot(0.5 * (e[:-1] + e[1:]), b["residual_rms"], "o-", label=f"{c} [{UNITS[c]}]")
        ax.set_xlabel("|ay| predicted by the baseline [m/s^2]")
        ax.set_ylabel("baseline residual rms [channel unit]")
        ax.legend(fontsize=7)
        figs.append(
            (
                "Residual against |ay| (tyre saturation diagnostic)",
                figure(fig, "Baseline residual rms in |ay| quartile bins against |ay| in m/s^2"),
            )
        )
    if "beta" in outs:
        fig = new_figure(10, 3.2)
        ax = fig.add_subplot(111)
        for j, (k, c) in enumerate(pr.segs):
            if c != "beta":
                continue
            run = d.runs[k]
            ax.plot(
                run.t,
                np.degrees(run.sig["beta"]),
                color="0.5",
                lw=0.8,
                label="measured" if k == 0 else None,
            )
            ax.plot(run.t, np.degrees(pf[j]), "b-", lw=0.9, label="predicted" if k == 0 else None)
        ax.set_xlabel("t [s]")
        ax.set_ylabel("sideslip beta [deg]")
        ax.legend(fontsize=7)
        figs.append(
            (
                "Sideslip: predicted and measured",
                figure(
                    fig, "Measured and free-run predicted sideslip angle in deg against time in s"
                ),
            )
        )
    return figs
