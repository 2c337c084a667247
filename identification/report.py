"""The identification report: ``identification.json`` (FORMAT.md §2) and ``report.html``.

The JSON holds no time stamps, paths or timings, so the same input gives the same bytes.
Floats are rounded to 6 significant digits.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from aerohandling.core.report import (
    Cell,
    Items,
    Page,
    Text,
    fmt_num,
    fmt_p,
    render_page,
    table,
)

from . import plausibility
from .core import ALPHA, AMBIGUOUS, DBIC_MAX, Attempt, ChannelFit, Diagnosis, LoopResult, Step
from .protocols import Session
from .stats import pooled_acf

FORMAT = "aerohandling-identification/1"


def _r(x: Any) -> Any:
    """Round floats to 6 significant digits, recursively; non-finite -> None."""
    if isinstance(x, dict):
        return {str(k): _r(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_r(v) for v in x]
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        v = float(x)
        if not math.isfinite(v):
            return None
        return float(f"{v:.6g}")
    return x


ACF_LAGS = 25  # lags of the residual-correlation figures, in samples


def plot_residual_acf(
    ax: Any, channel: str, result: LoopResult, lag_step: float, lag_unit: str
) -> None:
    """Whitened-residual autocorrelation of the baseline and final fit of ``channel`` at lags
    1..:data:`ACF_LAGS`, with the 99 % white-noise bounds +-2.576 / sqrt(n).

    ``lag_step``: one sample's lag in ``lag_unit`` (e.g. 1000 / fs for ms)."""
    for name, fit, c in (
        ("baseline", result.base[channel], "r"),
        ("final", result.final[channel], "b"),
    ):
        n = sum(w.size for w in fit.white)
        ax.plot(np.arange(1, ACF_LAGS + 1) * lag_step, pooled_acf(fit.white, ACF_LAGS), c + "o-",
                ms=3, label=name)  # fmt: skip
        ax.axhline(2.576 / np.sqrt(n), color="k", ls=":")
        ax.axhline(-2.576 / np.sqrt(n), color="k", ls=":")
    ax.set_title(f"{channel}: whitened residual ACF (99 % bounds)", fontsize=10)
    ax.set_xlabel(f"lag [{lag_unit}]")
    ax.set_ylabel("autocorrelation [-]")
    ax.legend(fontsize=7)


def plot_residual_ccf(
    ax: Any, channel: str, result: LoopResult, lag_step: float, lag_unit: str, input_name: str
) -> None:
    """Residual-input cross-correlation of the baseline and final fit of ``channel`` (the
    diagnosis' ``ccf`` array, lags -m..m) with Ljung's 99 % bounds (``ccf_bound``)."""
    for name, dg, c in (("baseline", result.base_diag[channel], "r"),
                        ("final", result.final_diag[channel], "b")):  # fmt: skip
        cc = dg.arrays["ccf"]
        m = (cc.size - 1) // 2
        ax.plot(np.arange(-m, m + 1) * lag_step, cc, c + "o-", ms=3, label=name)
        ax.axhline(dg.arrays["ccf_bound"], color="k", ls=":")
        ax.axhline(-dg.arrays["ccf_bound"], color="k", ls=":")
    ax.set_title(f"{channel}: residual-{input_name} CCF (Ljung's 99 % bounds)", fontsize=10)
    ax.set_xlabel(f"lag [{lag_unit}]")
    ax.set_ylabel("cross-correlation [-]")


def model_name(base: str, fits: Mapping[str, ChannelFit]) -> str:
    parts = [base]
    for ch, f in fits.items():
        for t in f.terms:
            if t.effect == "base" or t.get("in_base"):
                continue
            parts.append(f"{t.effect}[{ch}{'/' + t.target if t.target else ''}]")
    return "+".join(parts)


def _tests(diags: Mapping[str, Diagnosis]) -> dict:
    keys: list[str] = []
    for d in diags.values():
        for k in d.tests:
            if k not in keys:
                keys.append(k)
    out = {k: min(d.tests.get(k, 1.0) for d in diags.values()) for k in keys}
    out["by_channel"] = {ch: dict(d.tests) for ch, d in diags.items()}
    return out


def _params(session: Session, fits: Mapping[str, ChannelFit]) -> tuple[dict, dict]:
    vals, cis = {}, {}
    for ch, f in fits.items():
        for i, t in enumerate(f.terms):
            v, c = session.report_term(f, i)
            for n in v:
                # the term's own channel: in a joint problem (vehicle tests, "r+ay") each
                # term names the output it acts on; elsewhere it is the fit's channel
                key = f"{t.channel or ch}.{t.effect}{'/' + t.target if t.target else ''}.{n}"
                vals[key] = v[n]
                if n in c:
                    cis[key] = c[n]
    return vals, cis


def _unexplained(result: LoopResult) -> list[dict]:
    out: list[dict] = []
    seen = set()
    for ch, d in result.final_diag.items():
        groups: dict[tuple, list] = {}
        for f in d.findings:
            fq = None if f.frequency_hz is None else round(float(f.frequency_hz), 3)
            groups.setdefault((f.family, fq), []).append(f)
        for (fam, fq), fs in groups.items():
            key = (ch, fam, fq)
            if key in seen:
                continue
            seen.add(key)
            desc = fs[0].description
            if len(fs) > 1:
                desc += f" (and {len(fs) - 1} more)"
            out.append(
                {
                    "channel": ch,
                    "description": f"{fam}: {desc}; no candidate effect explains it",
                    "frequency_hz": fq,
                    "p_value": min(f.p_value for f in fs),
                }
            )
    return out


def _not_identifiable(result: LoopResult) -> list[dict]:
    last: dict[tuple, Any] = {}
    for a in result.attempts:
        last[(a.term.effect, a.term.channel, a.term.target)] = a
    out = []
    for (eff, ch, tgt), a in last.items():
        if a.reason.startswith("not identifiable"):
            out.append({"effect": eff, "channel": ch, "target": tgt, "reason": a.reason})
    return out


def _label(effect: str, channel: str, target: str | None) -> str:
    return f"{effect} on {channel}{'/' + target if target else ''}"


def outcome(result: LoopResult, a: Attempt) -> tuple[str, str]:
    """What became of a candidate: ('added', why), ('not added', why) or ('rejected', the
    acceptance rule's reason). A candidate that passed the rule is added only if it has the
    lowest delta-BIC of its channel's round and its channel's is the lowest of all channels;
    the others of that round are not added (the loop then re-diagnoses and tries again)."""
    step = next((s for s in result.steps if s.term is a.term), None)
    if step is not None:
        if any(d < step.delta_bic for _, _, d in step.alternatives):
            return "added", (
                "passed the acceptance rule; a near tie (delta-BIC within "
                f"{AMBIGUOUS:g}) decided by the lowest held-out free-run NRMSE"
            )
        return "added", "passed the acceptance rule with the lowest delta-BIC of its round"
    if not a.accepted:
        return "rejected", a.reason
    rivals = [b for b in result.attempts if b.round == a.round and _pch(b) == _pch(a)]
    won = next((s for s in result.steps if any(s.term is b.term for b in rivals)), None)
    if won is not None:
        w = _label(won.term.effect, won.term.channel, won.term.target)
        if a.delta_bic < won.delta_bic:
            return "not added", (
                f"passed the acceptance rule and fitted better (delta-BIC {a.delta_bic:.4g} "
                f"against {won.delta_bic:.4g}), but within the near-tie margin {w} predicted "
                f"the held-out data better (NRMSE {won.validation_after:.4g} against "
                f"{a.validation_after:.4g}) and was added instead"
            )
        return "not added", (
            f"passed the acceptance rule, but {w} fitted better (delta-BIC "
            f"{won.delta_bic:.4g} against {a.delta_bic:.4g}) and was added instead"
        )
    return "not added", "passed the acceptance rule; the loop stopped before adding it"


def build_json(session: Session, result: LoopResult, data_name: str, model: str) -> dict:
    base_fits, final_fits = result.base, result.final
    bp, bci = _params(session, base_fits)
    fp, fci = _params(session, final_fits)
    steps = []
    for s in result.steps:
        ch = s.term.channel
        before = dict(current_fits_before(result, s))
        after = dict(before)
        after[s.fit_after.channel] = s.fit_after  # a joint problem's channel may differ
        pv, pc = session.report_term(s.fit_after, len(s.fit_after.terms) - 1)
        steps.append(
            {
                "effect": s.term.effect,
                "channel": ch,
                "target": s.term.target,
                "parameters": pv,
                "ci95": pc,
                "delta_bic": s.delta_bic,
                "nrmse_before": _pick(session.nrmse(before), ch, s.fit_after.channel),
                "nrmse_after": _pick(session.nrmse(after), ch, s.fit_after.channel),
                "nrmse_groups_before": {
                    k: v for k, v in session.nrmse_groups(before).items() if k.startswith(ch)
                },
                "nrmse_groups_after": {
                    k: v for k, v in session.nrmse_groups(after).items() if k.startswith(ch)
                },
                "evidence": session.evidence(s),
                "alternatives": [
                    {"effect": e, "target": t, "delta_bic": d} for e, t, d in s.alternatives
                ],
                "validation_nrmse_before": s.validation_before,
                "validation_nrmse_after": s.validation_after,
            }
        )
    attempts = [
        {
            "round": a.round,
            "effect": a.term.effect,
            "channel": a.term.channel,
            "target": a.term.target,
            "delta_bic": a.delta_bic,
            "accepted": a.accepted,
            "reason": a.reason,
            "parameters": session.report_term(a.fit, len(a.fit.terms) - 1)[0] if a.fit else {},
            "validation_nrmse_before": a.validation_before,
            "validation_nrmse_after": a.validation_after,
            "added": outcome(result, a)[0] == "added",
            "outcome": outcome(result, a)[0],
            "outcome_reason": outcome(result, a)[1],
        }
        for a in result.attempts
    ]
    doc = {
        "format": FORMAT,
        "data": data_name,
        "kind": session.kind,
        "base_model": model,
        "settings": {
            "alpha": ALPHA,
            "delta_bic_max": DBIC_MAX,
            "acceptance": "delta-BIC on whitened residuals < -10, 95 % interval (HAC + "
            "fixed-parameter uncertainty) excluding zero, plausible sign and size",
            "multiple_testing": "Holm over all residual tests of a channel",
        },
        "baseline": {
            "nrmse": session.nrmse(base_fits),
            "nrmse_groups": session.nrmse_groups(base_fits),
            "bic": sum(f.bic for f in base_fits.values()),
            "bic_by_channel": {ch: f.bic for ch, f in base_fits.items()},
            "parameters": bp,
            "ci95": bci,
            "tests": _tests(result.base_diag),
            "noise": {ch: f.noise.describe() for ch, f in base_fits.items()},
        },
        "steps": steps,
        "final": {
            "model": model_name(model, final_fits),
            "nrmse": session.nrmse(final_fits),
            "nrmse_groups": session.nrmse_groups(final_fits),
            "bic": sum(f.bic for f in final_fits.values()),
            "parameters": fp,
            "ci95": fci,
            "tests": _tests(result.final_diag),
            "residual_white": all(d.white for d in result.final_diag.values()),
            "unexplained": _unexplained(result),
            "not_identifiable": _not_identifiable(result),
        },
        "candidates": attempts,
    }
    # optional sections: each session says None (or {}) where its family has none
    static = session.static_parameters()
    if static is not None:
        doc["baseline"]["static"] = static
    free = session.free_fit_reference()
    if free is not None:
        doc["baseline"]["free_fit_reference"] = free
    doc.update(session.extra_sections(result))
    doc["notes"] = session.notes(result)
    doc["plausibility"] = plausibility.check(doc)  # [] when every parameter is plausible
    return _r(doc)


def _pick(nr: dict, ch: str, problem_channel: str) -> dict:
    """The step's channel; every output (and the joint value) for a joint problem."""
    return {ch: nr[ch]} if problem_channel == ch else dict(nr)


def current_fits_before(result: LoopResult, step: Step) -> dict[str, ChannelFit]:
    """Fits of every channel just before ``step`` was applied."""
    fits = dict(result.base)
    for s in result.steps:
        if s is step:
            break
        fits[s.fit_after.channel] = s.fit_after
    return fits


def _pch(a: Attempt) -> str:
    """The problem (fit) channel of an attempt: the term's channel unless a joint problem."""
    return a.fit.channel if a.fit is not None else a.term.channel


def summary_text(doc: dict) -> str:
    lines = [
        f"identification of {doc['data']} ({doc['kind']}) with base model '{doc['base_model']}'"
    ]
    b, f = doc["baseline"], doc["final"]
    nr = ", ".join(f"{k} {v:.3f}" for k, v in b["nrmse"].items())
    lines.append(f"  baseline NRMSE: {nr}")
    if not doc["steps"]:
        lines.append("  no missing effect found")
    for s in doc["steps"]:
        ps = ", ".join(
            f"{k} = {v:.4g}"
            + (f" [{s['ci95'][k][0]:.4g}, {s['ci95'][k][1]:.4g}]" if k in s["ci95"] else "")
            for k, v in s["parameters"].items()
        )
        ch = s["channel"]
        lines.append(
            f"  + {s['effect']} on {ch}{'/' + s['target'] if s['target'] else ''}: {ps}; "
            f"dBIC {s['delta_bic']:.4g}; NRMSE {ch} {s['nrmse_before'][ch]:.3f} -> "
            f"{s['nrmse_after'][ch]:.3f}"
        )
        if s.get("alternatives"):
            alt = ", ".join(f"{a['effect']} (dBIC {a['delta_bic']:.4g})" for a in s["alternatives"])
            lines.append(f"    (nearly as good, not distinguished by these data: {alt})")
            for a in s["alternatives"]:
                lines.append(
                    f"    near tie: {s['effect']}/{s['target'] or '-'} vs "
                    f"{a['effect']}/{a['target'] or '-'} (|dBIC difference| "
                    f"{abs(a['delta_bic'] - s['delta_bic']):.3g} < 10)"
                )
        if s.get("validation_nrmse_before") is not None:
            lines.append(
                f"    held-out free-run NRMSE {s['validation_nrmse_before']:.4f} -> "
                f"{s['validation_nrmse_after']:.4f}"
            )
    nr = ", ".join(f"{k} {v:.3f}" for k, v in f["nrmse"].items())
    lines.append(f"  final model {f['model']}: NRMSE {nr}; residual white: {f['residual_white']}")
    for u in f["unexplained"]:
        fq = "" if u["frequency_hz"] is None else f" at {u['frequency_hz']:g} Hz"
        lines.append(f"  unexplained on {u['channel']}{fq}: {u['description']}")
    for u in f["not_identifiable"]:
        lines.append(f"  not identifiable: {u['effect']} on {u['channel']}: {u['reason']}")
    val = doc.get("validation")
    if val and val.get("stages"):
        fmt = lambda d: ", ".join(f"{k} {v:.3f}" for k, v in d.items())  # noqa: E731
        lines.append(f"  held-out NRMSE: baseline {fmt(val['stages'][0]['validation'])}; "
                     f"final {fmt(val['final']['validation'])}")  # fmt: skip
    for c in doc.get("contradictions", []):
        lines.append(
            f"  CONTRADICTION {c['parameter']}: declared {c['declared']:.4g}, the data say "
            f"{c['identified']:.4g} [{c['ci95'][0]:.4g}, {c['ci95'][1]:.4g}] (95 %)"
        )
    for p in doc.get("plausibility", []):
        lines.append(
            f"  IMPLAUSIBLE {p['parameter']} = {p['value']} (allowed {p['allowed']}): "
            f"{p['likely_cause']}"
        )
    return "\n".join(lines)


# ----------------------------------------------------------------------------- HTML


def _params_text(params: dict, ci: dict) -> str:
    return "\n".join(
        f"{k} = {fmt_num(v)}"
        + (f" [{fmt_num(ci[k][0])}, {fmt_num(ci[k][1])}]" if k in ci and ci[k] else "")
        for k, v in params.items()
    )


def render_html(session: Session, result: LoopResult, doc: dict) -> str:
    figs = session.figures(result)
    b, f = doc["baseline"], doc["final"]
    st = doc["settings"]
    white = "yes" if f["residual_white"] else "no"
    lead = [
        Text(
            f"Final model {f['model']}: {len(doc['steps'])} effect(s) added to the base model "
            f"'{doc['base_model']}'; residual white: {white}."
        ),
        table(
            ("setting", "value"),
            [
                ("data", doc["data"]),
                ("kind", doc["kind"]),
                ("base model", doc["base_model"]),
                ("final model", f["model"]),
                ("residual white", white),
                ("acceptance rule", st["acceptance"]),
                ("residual tests", f"alpha = {fmt_num(st['alpha'])}; {st['multiple_testing']}"),
            ],
        ),
    ]
    page = Page(f"Identification of {doc['data']}", lead)
    rows = [
        [k, b["nrmse"][k], f["nrmse"][k], _delta(b["nrmse"][k], f["nrmse"][k])]
        for k in b["nrmse"]
    ] + [
        [k, b["nrmse_groups"][k], f["nrmse_groups"].get(k),
         _delta(b["nrmse_groups"][k], f["nrmse_groups"].get(k))]
        for k in b["nrmse_groups"]
    ]  # fmt: skip
    page.section(
        "Error before and after",
        table(("channel / group", "NRMSE baseline [-]", "NRMSE final [-]", "\u0394 [-]"), rows),
    )
    sec = page.section("Effects added")
    if doc["steps"]:
        sec.add(
            table(
                ("effect", "channel", "parameters [95 % interval]", "dBIC",
                 "NRMSE before \u2192 after", "evidence"),
                [
                    [
                        s["effect"],
                        s["channel"] + ("/" + s["target"] if s["target"] else ""),
                        _params_text(s["parameters"], s["ci95"]),
                        s["delta_bic"],
                        f"{fmt_num(s['nrmse_before'][s['channel']], '.3f')} \u2192 "
                        f"{fmt_num(s['nrmse_after'][s['channel']], '.3f')}",
                        s["evidence"],
                    ]
                    for s in doc["steps"]
                ],
            )
        )  # fmt: skip
        alts = [
            f"{s['effect']} on {s['channel']}: "
            + ", ".join(
                f"{a['effect']} (dBIC {fmt_num(a['delta_bic'])})" for a in s["alternatives"]
            )
            for s in doc["steps"]
            if s.get("alternatives")
        ]
        if alts:
            sec.add(
                Text("Nearly as good, not distinguished by these data:", "note"), Items(tuple(alts))
            )
    else:
        sec.add(Text("No missing effect was accepted."))
    if f["unexplained"]:
        page.section(
            "Unexplained residual structure",
            table(
                ("channel", "frequency [Hz]", "p-value", "description"),
                [[u["channel"], u["frequency_hz"], Cell(fmt_p(u.get("p_value")), num=True),
                  u["description"]] for u in f["unexplained"]],
            ),
        )  # fmt: skip
    if f["not_identifiable"]:
        page.section(
            "Not identifiable from this design",
            table(
                ("effect", "channel", "reason"),
                [[u["effect"], u["channel"], u["reason"]] for u in f["not_identifiable"]],
            ),
        )
    val = doc.get("validation")
    if val and val.get("stages"):
        keys = list(val["final"]["validation"])
        vrows = [
            [row["stage"]]
            + [row["estimation"].get(k) for k in keys]
            + [row["validation"].get(k) for k in keys]
            for row in val["stages"] + [{"stage": "final", **val["final"]}]
        ]
        page.section(
            "Estimation and held-out error",
            Text(f"Held out: {val.get('held_out', '')}. {val.get('measure', '')}.", "note"),
            table(
                ["model"]
                + [f"{k} estimation NRMSE [-]" for k in keys]
                + [f"{k} held-out NRMSE [-]" for k in keys],
                vrows,
            ),
        )
    if doc.get("contradictions"):
        page.section(
            "Declared parameters contradicted by the data",
            table(
                ("parameter", "declared", "identified", "95 % interval"),
                [[c["parameter"], c["declared"], c["identified"],
                  f"[{fmt_num(c['ci95'][0])}, {fmt_num(c['ci95'][1])}]"]
                 for c in doc["contradictions"]],
            ),
        )  # fmt: skip
    implausible = doc.get("plausibility", [])
    page.section(
        "Plausibility of the identified parameters",
        table(
            ("parameter", "value", "allowed", "likely cause"),
            [[p["parameter"], p["value"], p["allowed"], p["likely_cause"]] for p in implausible],
        )
        if implausible
        else Text("Every checked parameter lies within its physical range."),
    )
    keys = [k for k in b["tests"] if k != "by_channel"]
    page.section(
        "Residual tests (p-values)",
        Text(
            f"Each test's p-value per channel, for the base and the final model; a residual "
            f"counts as white when no test rejects at alpha = {fmt_num(st['alpha'])} "
            f"({st['multiple_testing']}). Values below 1e-16 print as '< 1e-16': the tail "
            "probabilities lose every digit there.",
            "note",
        ),
        table(
            ["channel", "model"] + keys,
            [
                [ch, stage]
                + [Cell(fmt_p(d["tests"]["by_channel"][ch].get(k)), num=True) for k in keys]
                for ch in b["tests"]["by_channel"]
                for stage, d in (("baseline", b), ("final", f))
            ],
        ),
    )
    page.section(
        "Parameters",
        Text("Final model; values in each parameter's own unit (docs/data_formats.md §2).", "note"),
        table(
            ("parameter", "value", "95 % interval"),
            [
                [k, v, Cell(f"[{fmt_num(f['ci95'][k][0])}, {fmt_num(f['ci95'][k][1])}]"
                            if f["ci95"].get(k) else "\u2013", num=True)]
                for k, v in f["parameters"].items()
            ],
        ),
    )  # fmt: skip
    for title, fig in figs:
        page.section(title, fig)
    if doc.get("notes"):
        page.section("Notes", Items(tuple(doc["notes"])))
    outcome_cls = {"added": "added", "not added": "not-added", "rejected": "rejected"}
    cands = doc["candidates"]
    page.section(
        "Candidates tried",
        Text(
            "Every candidate effect the diagnosis called for, per round: 'added' joined the "
            "model; 'not added' passed the acceptance rule but another candidate of the same "
            "channel fitted better; 'rejected' failed the rule (reason given).",
            "note",
        ),
        table(
            ("round", "effect", "channel", "dBIC", "outcome", "reason"),
            [
                [
                    a["round"],
                    a["effect"],
                    a["channel"] + ("/" + a["target"] if a["target"] else ""),
                    a["delta_bic"],
                    Cell(a["outcome"], outcome_cls.get(a["outcome"], "")),
                    a["outcome_reason"],
                ]
                for a in cands
            ],
        )
        if cands
        else Text("None: every residual was white under the base model."),
    )
    return render_page(page)


def _delta(before: float | None, after: float | None) -> Cell:
    if before is None or after is None:
        return Cell("\u2013", num=True)
    return Cell(fmt_num(after - before, "+.3g"), num=True)
