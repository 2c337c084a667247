"""Self-contained HTML report of a campaign (figures inline as PNG, no external files)."""

from __future__ import annotations

import base64
import html
import io
from pathlib import Path
from typing import Any

import numpy as np
from scipy.signal import welch

from .campaign import CampaignSpec
from .stats import claim_drivers
from .traces import load_traces

_CSS = """
body{font-family:system-ui,sans-serif;margin:2em auto;max-width:1100px;color:#222}
table{border-collapse:collapse;margin:1em 0;font-size:0.9em}
th,td{border:1px solid #ccc;padding:3px 8px;text-align:right}
th{background:#f3f3f3} td.l,th.l{text-align:left}
.improved{background:#d9f2d9} .worse{background:#f6d5d5} .unchanged{background:#f2f2f2}
img{max-width:100%} h2{border-bottom:1px solid #ddd;padding-bottom:3px}
.note{color:#555;font-size:0.9em}
"""


def _figure(w: float = 9.0, h: float = 3.2):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(w, h), dpi=90)
    FigureCanvasAgg(fig)
    return fig


def _png(fig) -> str:
    buf = io.BytesIO()
    fig.tight_layout()
    fig.savefig(buf, format="png")
    data = base64.b64encode(buf.getvalue()).decode()
    return f'<img alt="figure" src="data:image/png;base64,{data}">'


def _fmt(v: Any) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return "nan" if not np.isfinite(v) else f"{v:.4g}"
    return html.escape(str(v))


def _bars(spec: CampaignSpec, summary: dict[str, Any]) -> str:
    parts = []
    metrics = [(a, v.metric, v.scenario) for a, v in spec.verdicts.items()]
    for attr, metric, scenario in metrics:
        rows = [
            m for m in summary["metrics"] if m["metric"] == metric and m["scenario"] == scenario
        ]
        drivers = sorted({m["driver"] for m in rows})
        fig = _figure(9, 2.8)
        ax = fig.add_subplot(111)
        width = 0.8 / max(len(spec.configurations), 1)
        for i, cfg in enumerate(spec.configurations):
            sel = [
                next((m for m in rows if m["driver"] == d and m["configuration"] == cfg), None)
                for d in drivers
            ]
            mean = np.array([m["mean"] if m and m["mean"] is not None else np.nan for m in sel])
            lo = np.array([m["ci95"][0] if m and m["ci95"][0] is not None else np.nan for m in sel])
            hi = np.array([m["ci95"][1] if m and m["ci95"][1] is not None else np.nan for m in sel])
            x = np.arange(len(drivers)) + i * width
            ax.bar(x, mean, width, label=cfg, yerr=[mean - lo, hi - mean], capsize=3)
        ax.set_xticks(np.arange(len(drivers)) + width * (len(spec.configurations) - 1) / 2)
        ax.set_xticklabels(drivers)
        unit = rows[0]["unit"] if rows else ""
        ax.set_ylabel(f"{metric} [{unit}]", fontsize=8)
        ax.set_title(f"{attr}: {metric} (mean, 95 % CI over seeds)", fontsize=9)
        ax.legend(fontsize=8)
        parts.append(_png(fig))
    return "\n".join(parts)


def _trace_figs(spec: CampaignSpec, traces: dict) -> str:
    parts = []
    for label, sc in spec.scenarios.items():
        if sc.scenario == "weave":
            continue
        for drv in sc.drivers or list(spec.drivers):
            fig = _figure(9, 3.0)
            ax1, ax2 = fig.add_subplot(121), fig.add_subplot(122)
            for cfg in spec.configurations:
                tr = traces.get((label, cfg, drv))
                if tr is None:
                    continue
                keep = tr["t"] <= 20.0
                ax1.plot(tr["t"][keep], np.degrees(tr["delta_sw"][keep]), lw=0.8, label=cfg)
                ax2.plot(tr["t"][keep], np.degrees(tr["r"][keep]), lw=0.8, label=cfg)
            ax1.set_title(f"{label}, {drv}: steering-wheel angle, deg", fontsize=9)
            ax2.set_title("yaw rate, deg/s", fontsize=9)
            for ax in (ax1, ax2):
                ax.set_xlabel("t, s", fontsize=8)
                ax.legend(fontsize=7)
            parts.append(_png(fig))
    return "\n".join(parts)


def _psd_figs(spec: CampaignSpec, traces: dict) -> str:
    label = next((k for k, s in spec.scenarios.items() if s.scenario != "weave"), None)
    if label is None:
        return ""
    drv = (spec.scenarios[label].drivers or list(spec.drivers))[0]
    fig = _figure(9, 3.0)
    axes = fig.add_subplot(121), fig.add_subplot(122)
    for cfg in spec.configurations:
        tr = traces.get((label, cfg, drv))
        if tr is None:
            continue
        fs = 1.0 / float(np.median(np.diff(tr["t"])))
        for ax, ch, name in ((axes[0], "M_z_aero", "yawing"), (axes[1], "M_x_aero", "rolling")):
            f, p = welch(tr[ch].astype(float), fs=fs, nperseg=min(2048, tr[ch].size))
            ax.loglog(f[1:], p[1:], lw=0.9, label=cfg)
            ax.set_title(f"aero {name} moment PSD, (N m)^2/Hz", fontsize=9)
            ax.set_xlabel("f, Hz", fontsize=8)
    for ax in axes:
        ax.legend(fontsize=7)
    return _png(fig)


def _loop_figs(spec: CampaignSpec, traces: dict) -> str:
    parts = []
    for label, sc in spec.scenarios.items():
        if sc.scenario != "weave":
            continue
        drv = (sc.drivers or list(spec.drivers))[0]
        fig = _figure(9, 3.2)
        ax1, ax2 = fig.add_subplot(121), fig.add_subplot(122)
        for cfg in spec.configurations:
            tr = traces.get((label, cfg, drv))
            if tr is None:
                continue
            keep = tr["t"] > 10.0
            ax1.plot(tr["a_y"][keep] / 9.80665, tr["T_sw"][keep], lw=0.8, label=cfg)
            ax2.plot(np.degrees(tr["delta_sw"][keep]), tr["T_sw"][keep], lw=0.8, label=cfg)
        ax1.set_xlabel("a_y, g", fontsize=8)
        ax1.set_ylabel("T_sw, N m", fontsize=8)
        ax1.set_title(f"{label}: torque vs lateral acceleration", fontsize=9)
        ax2.set_xlabel("SWA, deg", fontsize=8)
        ax2.set_title("torque vs steering-wheel angle", fontsize=9)
        for ax in (ax1, ax2):
            ax.legend(fontsize=7)
        parts.append(_png(fig))
    return "\n".join(parts)


def _verdict_table(summary: dict[str, Any]) -> str:
    head = (
        "attribute",
        "configuration",
        "reference",
        "driver",
        "metric",
        "relative change",
        "95 % CI",
        "pairs",
        "verdict",
    )
    rows = []
    for v in summary["verdicts"]:
        ci = v["ci95"]
        rows.append(
            f'<tr><td class="l">{v["attribute"]}</td><td class="l">{v["configuration"]}</td>'
            f'<td class="l">{v["reference"]}</td><td class="l">{v["driver"]}</td>'
            f'<td class="l">{v["metric"]}</td><td>{_pct(v["relative_change"])}</td>'
            f"<td>[{_pct(ci[0])}, {_pct(ci[1])}]</td><td>{v['n_pairs']}</td>"
            f'<td class="{v["verdict"]}">{v["verdict"]}</td></tr>'
        )
    return _table(head, rows)


def _pct(v: Any) -> str:
    return "-" if v is None or not np.isfinite(v) else f"{100 * v:+.1f} %"


def _table(head: tuple[str, ...], rows: list[str]) -> str:
    th = "".join(f'<th class="l">{h}</th>' for h in head)
    return f"<table><tr>{th}</tr>{''.join(rows)}</table>"


def _claims_table(summary: dict[str, Any]) -> str:
    drivers = claim_drivers(summary["claims"])
    head = ("attribute", "seed: four drivers (subjective)", *drivers)
    rows = []
    for c in summary["claims"]:
        cells = "".join(f'<td class="{c.get(d, "")}">{c.get(d, "-")}</td>' for d in drivers)
        rows.append(
            f'<tr><td class="l">{c["attribute"]}</td>'
            f'<td class="{c["seed_subjective"]}">{c["seed_subjective"]}</td>{cells}</tr>'
        )
    return _table(head, rows)


def _metric_table(summary: dict[str, Any]) -> str:
    head = (
        "scenario",
        "driver",
        "metric",
        "unit",
        "configuration",
        "mean",
        "95 % CI",
        "n",
        "terminated",
    )
    rows = []
    for m in summary["metrics"]:
        ci = m["ci95"]
        rows.append(
            f'<tr><td class="l">{m["scenario"]}</td><td class="l">{m["driver"]}</td>'
            f'<td class="l">{m["metric"]}</td><td class="l">{html.escape(m["unit"])}</td>'
            f'<td class="l">{m["configuration"]}</td><td>{_fmt(m["mean"])}</td>'
            f"<td>[{_fmt(ci[0])}, {_fmt(ci[1])}]</td><td>{m['n']}</td>"
            f"<td>{m['terminated']}</td></tr>"
        )
    return _table(head, rows)


def render_report(
    spec: CampaignSpec, summary: dict[str, Any], out_dir: Path, info: dict[str, Any]
) -> str:
    """The report page as a string (``summary`` is the summary.json document)."""
    traces = load_traces(out_dir, spec.seed_list[0])
    meta = "".join(f"<li>{html.escape(k)}: {html.escape(str(v))}</li>" for k, v in info.items())
    return f"""<!DOCTYPE html><html><head><meta charset="utf-8">
<title>aerohandling evaluation: {html.escape(spec.name)}</title><style>{_CSS}</style></head><body>
<h1>aerohandling evaluation: {html.escape(spec.name)}</h1>
<p>{html.escape(spec.description)}</p><ul>{meta}</ul>
<h2>Verdicts against {html.escape(spec.reference)}</h2>
<p class="note">Paired by seed (common random numbers); relative change of the mean with a
paired bootstrap {int(100 * spec.confidence)} % CI; <em>unchanged</em> whenever the CI contains
zero. Metrics per attribute were declared in the campaign file before the run.</p>
{_verdict_table(summary)}
<h2>Claims: the seed's track test beside the framework</h2>
<p class="note">Seed §4.2.3: four experienced drivers rated the combi-lamp VG better than
baseline on every attribute at 120 km/h. Columns on the right: the framework's objective verdict
per driver model.</p>
{_claims_table(summary)}
<h2>Verdict metrics</h2>{_bars(spec, summary)}
<h2>Steering and yaw-rate traces (first seed, first 20 s)</h2>{_trace_figs(spec, traces)}
<h2>Aero moments per configuration</h2>{_psd_figs(spec, traces)}
<h2>On-centre (ISO 13674-1 weave)</h2>{_loop_figs(spec, traces)}
<h2>All metrics</h2>{_metric_table(summary)}
</body></html>"""
