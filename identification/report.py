"""The identification report: ``identification.json`` (FORMAT.md §2) and ``report.html``.

The JSON holds no time stamps, paths or timings, so the same input gives the same bytes.
Floats are rounded to 6 significant digits.
"""

from __future__ import annotations

import base64
import html
import io
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from .core import ALPHA, DBIC_MAX, ChannelFit, Diagnosis, LoopResult, Step
from .protocols import Session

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
                key = f"{ch}.{t.effect}{'/' + t.target if t.target else ''}.{n}"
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


def build_json(session: Session, result: LoopResult, data_name: str, model: str) -> dict:
    base_fits, final_fits = result.base, result.final
    bp, bci = _params(session, base_fits)
    fp, fci = _params(session, final_fits)
    steps = []
    for s in result.steps:
        ch = s.term.channel
        before = dict(current_fits_before(result, s))
        after = dict(before)
        after[ch] = s.fit_after
        pv, pc = session.report_term(s.fit_after, len(s.fit_after.terms) - 1)
        steps.append(
            {
                "effect": s.term.effect,
                "channel": ch,
                "target": s.term.target,
                "parameters": pv,
                "ci95": pc,
                "delta_bic": s.delta_bic,
                "nrmse_before": {ch: session.nrmse(before)[ch]},
                "nrmse_after": {ch: session.nrmse(after)[ch]},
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
    return _r(doc)


def current_fits_before(result: LoopResult, step: Step) -> dict[str, ChannelFit]:
    """Fits of every channel just before ``step`` was applied."""
    fits = dict(result.base)
    for s in result.steps:
        if s is step:
            break
        fits[s.term.channel] = s.fit_after
    return fits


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
    nr = ", ".join(f"{k} {v:.3f}" for k, v in f["nrmse"].items())
    lines.append(f"  final model {f['model']}: NRMSE {nr}; residual white: {f['residual_white']}")
    for u in f["unexplained"]:
        fq = "" if u["frequency_hz"] is None else f" at {u['frequency_hz']:g} Hz"
        lines.append(f"  unexplained on {u['channel']}{fq}: {u['description']}")
    for u in f["not_identifiable"]:
        lines.append(f"  not identifiable: {u['effect']} on {u['channel']}: {u['reason']}")
    return "\n".join(lines)


# ----------------------------------------------------------------------------- HTML


def fig_png(fig) -> str:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90, bbox_inches="tight")
    import matplotlib.pyplot as plt

    plt.close(fig)
    return base64.b64encode(buf.getvalue()).decode("ascii")


def _table(rows: list[list[Any]], head: list[str]) -> str:
    def cell(v: Any) -> str:
        if isinstance(v, float):
            return f"{v:.4g}"
        return html.escape(str(v))

    h = "".join(f"<th>{html.escape(x)}</th>" for x in head)
    body = "".join("<tr>" + "".join(f"<td>{cell(v)}</td>" for v in r) + "</tr>" for r in rows)
    return f"<table><tr>{h}</tr>{body}</table>"


def render_html(session: Session, result: LoopResult, doc: dict) -> str:
    import matplotlib

    matplotlib.use("Agg", force=False)
    figs = session.figures(result)
    b, f = doc["baseline"], doc["final"]
    parts = [
        "<!DOCTYPE html><html><head><meta charset='utf-8'>",
        f"<title>identification: {html.escape(doc['data'])}</title>",
        "<style>body{font-family:sans-serif;max-width:1100px;margin:auto}"
        "table{border-collapse:collapse;margin:8px 0}td,th{border:1px solid #ccc;"
        "padding:3px 6px;font-size:13px}img{max-width:100%}"
        ".small{color:#555;font-size:13px}</style></head><body>",
        f"<h1>Identification of {html.escape(doc['data'])}</h1>",
        f"<p>kind <b>{html.escape(doc['kind'])}</b>, base model <b>"
        f"{html.escape(doc['base_model'])}</b>; final model <b>{html.escape(f['model'])}</b>; "
        f"residual white: <b>{f['residual_white']}</b>.</p>",
        "<h2>Error before and after</h2>",
        _table(
            [[k, b["nrmse"][k], f["nrmse"][k]] for k in b["nrmse"]]
            + [[k, b["nrmse_groups"][k], f["nrmse_groups"].get(k)] for k in b["nrmse_groups"]],
            ["channel / group", "NRMSE baseline", "NRMSE final"],
        ),
        "<h2>Steps</h2>",
    ]
    if doc["steps"]:
        parts.append(
            _table(
                [
                    [
                        s["effect"],
                        s["channel"] + ("/" + s["target"] if s["target"] else ""),
                        ", ".join(
                            f"{k} = {v:.4g}"
                            + (
                                f" [{s['ci95'][k][0]:.4g}, {s['ci95'][k][1]:.4g}]"
                                if k in s["ci95"]
                                else ""
                            )
                            for k, v in s["parameters"].items()
                        ),
                        s["delta_bic"],
                        s["evidence"],
                    ]
                    for s in doc["steps"]
                ],
                ["effect", "channel", "parameters (95 % interval)", "dBIC", "evidence"],
            )
        )
    else:
        parts.append("<p>No missing effect was accepted.</p>")
    if f["unexplained"]:
        parts.append("<h2>Unexplained residual structure</h2>")
        parts.append(
            _table(
                [[u["channel"], u["frequency_hz"], u["description"]] for u in f["unexplained"]],
                ["channel", "frequency (Hz)", "description"],
            )
        )
    if f["not_identifiable"]:
        parts.append("<h2>Not identifiable from this design</h2>")
        parts.append(
            _table(
                [[u["effect"], u["channel"], u["reason"]] for u in f["not_identifiable"]],
                ["effect", "channel", "reason"],
            )
        )
    parts.append("<h2>Residual tests (p-values)</h2>")
    keys = [k for k in b["tests"] if k != "by_channel"]
    parts.append(
        _table(
            [
                [ch, stage] + [d["tests"]["by_channel"][ch].get(k) for k in keys]
                for ch in b["tests"]["by_channel"]
                for stage, d in (("baseline", b), ("final", f))
            ],
            ["channel", "model"] + keys,
        )
    )
    parts.append("<h2>Parameters</h2>")
    parts.append(
        _table(
            [[k, v, str(f["ci95"].get(k, ""))] for k, v in f["parameters"].items()],
            ["parameter", "value", "95 % interval"],
        )
    )
    for title, png, caption in figs:
        parts.append(f"<h2>{html.escape(title)}</h2>")
        parts.append(f"<img alt='{html.escape(title)}' src='data:image/png;base64,{png}'>")
        if caption:
            parts.append(f"<p class='small'>{html.escape(caption)}</p>")
    if doc.get("notes"):
        parts.append("<h2>Notes</h2><ul>")
        parts += [f"<li>{html.escape(n)}</li>" for n in doc["notes"]]
        parts.append("</ul>")
    parts.append("<h2>Candidates tried</h2>")
    parts.append(
        _table(
            [
                [
                    a["round"],
                    a["effect"],
                    a["channel"] + ("/" + a["target"] if a["target"] else ""),
                    a["delta_bic"],
                    a["accepted"],
                    a["reason"],
                ]
                for a in doc["candidates"]
            ],
            ["round", "effect", "channel", "dBIC", "accepted", "reason"],
        )
    )
    parts.append("</body></html>")
    return "\n".join(parts)
