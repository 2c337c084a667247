"""Rewrite the performance tables of README.md and docs/*.md from the recorded results.

Every performance figure in the docs comes from ``benchmarks/results/performance.json``
(written by the benchmarks through ``benchmarks/_results.py``; the verdict table from
``benchmarks/results/verdicts.json``), between markers::

    <!-- perf:plant -->            a whole table (the markers on lines of their own)
    <!-- /perf:plant -->
    ... <!-- perf:campaign.warm_s -->62 s<!-- /perf:campaign.warm_s --> ...   one figure inline

so no figure is typed by hand and none appears twice with two values. A section not measured
yet renders as a line saying so and which benchmark records it.

    python benchmarks/render_tables.py            # rewrite what is out of date
    python benchmarks/render_tables.py --check    # exit 1 when a file is out of date (CI)

Section layouts (the keys each benchmark records; a missing key renders as "-"):

- ``env`` (bench_env.py): ``single`` {``bare|campaign|highway-env/precomputed|sample``:
  {us_per_step, ratio_steps (peer us / ours), ratio_sim_time}}, and
  ``vector_n1024_M_vehicle_steps_per_s`` {``linear|magic_formula/default|serial|parallel``}.
- ``mpc`` (bench_mpc.py): ``controller_step`` {case: {median_us, p99_us, reference_median_us,
  reference_p99_us, ratio_reference_over_default, shortcut_share}}, ``qp_solve_ms``
  {qpoases_median, qpoases_p99, ipopt_sparse_median, ipopt_condensed_median}.
- ``learned_driver`` (bench_learned_driver.py): ``inference`` {call: {median_us, p99_us,
  ratio_sb3_over_this}, act_batch_per_car_us_n1024, parity {max_abs_vs_sb3_predict_batch,
  max_abs_vs_sb3_predict_single, batch_rows_bitwise_equal}}, ``sdlp_ratio_learned_over_mpc``.
- ``campaign`` (bench_campaign.py): evaluate_s_ / process_s_ batched_warm, per_run_warm,
  batched_cold; speedup_batched_vs_per_run, kernel_warmup_s_cold, runs, workers.
- ``plant``, ``threading``, ``compile`` (bench_plant.py): see that script.
- ``ident_*`` tables come from ``benchmarks/results/identification.json``
  (bench_identification.py): ``ident_independent_KIND`` (section ``independent``:
  ``kinds`` {KIND: :func:`aerohandling.identification.bench_independent.summarize`}),
  ``ident_synth_KIND`` (section ``synth``: ``kinds`` {KIND: rows of
  :func:`aerohandling.identification.bench.summarize`}), ``ident_cli`` (section ``cli``:
  ``commands`` {command: median wall s}, ``repeats``).
Every section carries ``context`` (date, load average at start and end, commit).
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
RESULTS = HERE / "results" / "performance.json"
VERDICTS = HERE / "results" / "verdicts.json"
IDENTIFICATION = HERE / "results" / "identification.json"

MARKER = re.compile(r"<!-- perf:([A-Za-z0-9_.]+) -->(.*?)<!-- /perf:\1 -->", re.DOTALL)
OPENING = re.compile(r"<!-- (/?)perf:([A-Za-z0-9_.]+) -->")

SOURCES = {  # section: the benchmark that records it
    "env": "bench_env.py",
    "mpc": "bench_mpc.py",
    "learned_driver": "bench_learned_driver.py",
    "campaign": "bench_campaign.py",
    "plant": "bench_plant.py",
    "threading": "bench_plant.py",
    "compile": "bench_plant.py",
    "verdicts": "bench_verdicts.py",
    "independent": "bench_identification.py --independent",
    "synth": "bench_identification.py",
    "cli": "bench_identification.py --independent",
    "vehicle_roll_nulls": "bench_vehicle_roll_nulls.py",
}
IDENT_KINDS = ("vehicle_test", "forced_oscillation", "load_time_series")


class RenderError(ValueError):
    """A marker or a results file the renderer cannot use; the message names file and marker."""


class MissingSection(LookupError):
    """A table's part of a recorded section is not there (yet): rendered as "Not measured
    yet". Only this is caught; any other error of a renderer is a bug and propagates."""


def num(v: Any, digits: int = 3) -> str:
    """A figure to ``digits`` significant digits ("-" when absent or not finite)."""
    if v is None or isinstance(v, bool) or not isinstance(v, (int, float)):
        return "-" if v is None else str(v)
    if not math.isfinite(v):
        return "-"
    if v == 0:
        return "0"
    mag = math.floor(math.log10(abs(v)))
    decimals = max(0, digits - 1 - mag)
    return f"{v:.{decimals}f}"


def ratio(v: Any) -> str:
    """A ratio as 1.23x (two decimals below 10, then fewer)."""
    if v is None or isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        return "-"
    return f"{v:.2f}x" if abs(v) < 10 else f"{v:.1f}x" if abs(v) < 100 else f"{v:.0f}x"


def _get(d: Any, *keys: str) -> Any:
    for k in keys:
        if not isinstance(d, dict) or k not in d:
            return None
        d = d[k]
    return d


def _load(ctx: dict | None) -> str:
    """Load average of a measurement: 1-min average at start - at end."""
    if not ctx:
        return "-"
    a, b = ctx.get("load_average_start"), ctx.get("load_average_end")
    parts = [num(x[0], 2) for x in (a, b) if x]
    return "-".join(parts) if parts else "-"


def _table(head: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def _caption(name: str, sec: dict) -> str:
    ctx = sec.get("context") or {}
    bits = [f"`benchmarks/{SOURCES.get(name, '?')}`"]
    if ctx.get("date"):
        bits.append(str(ctx["date"]))
    if ctx.get("cpus"):
        bits.append(f"{ctx['cpus']} cores")
    bits.append(f"load average {_load(ctx)}")
    if ctx.get("commit"):
        bits.append(f"commit {ctx['commit']}")
    same_run = (
        ""
        if name in ("compile", "independent", "synth", "cli", "vehicle_roll_nulls")
        else "; peers and references in the same run"
    )
    return "Measured by " + ", ".join(bits) + same_run + "."


ENV_SETUPS = {"bare": "bare (defaults)", "campaign": "campaign setup (privileged info, road A)"}
ENV_SOURCES = {"precomputed": "precomputed", "sample": "`action_space.sample()`"}
TYRES = {"linear": "linear tyres", "magic_formula": "MF tyres"}


def table_env(sec: dict) -> str:
    single = sec.get("single") or {}
    rows = []
    for setup, what in ENV_SETUPS.items():
        for source, how in ENV_SOURCES.items():
            r, peer = single.get(f"{setup}/{source}"), single.get(f"highway-env/{source}")
            if r is None:
                continue
            rows.append([what, how, num(r.get("us_per_step")),
                         num(_get(peer, "us_per_step")), ratio(r.get("ratio_steps")),
                         ratio(r.get("ratio_sim_time"))])  # fmt: skip
    out = _table(["single env via `gym.make`", "actions", "aerohandling us/step",
                  "highway-env us/step", "ratio per step", "ratio per simulated second"],
                 rows)  # fmt: skip
    vec = sec.get("vector_n1024_M_vehicle_steps_per_s") or {}
    resets = sec.get("vector_n1024_resets_per_step") or {}
    if vec:
        vrows = []
        for t in TYRES:
            for suffix, how in (("/held", "held in lane"), ("", "constant actions")):
                if f"{t}/default{suffix}" not in vec:
                    continue
                vrows.append([TYRES.get(t, t), how, num(resets.get(f"{t}/default{suffix}")),
                              *(num(vec.get(f"{t}/{k}{suffix}")) for k in
                                ("default", "serial", "parallel"))])  # fmt: skip
        out += "\n\n" + _table(["vector env N = 1024, M vehicle-steps/s", "actions",
                                 "car resets per step", "default kernel", "serial", "parallel"],
                                vrows)  # fmt: skip
        out += ("\n\nHeld in lane: a proportional lane hold computed in numpy each step (in the "
                "timed loop); constant actions: cars leave the lane and reset (a reset is "
                "0.3-0.5 ms of Python per car).")  # fmt: skip
    return out


def table_mpc(sec: dict) -> str:
    rows = []
    for label, r in (sec.get("controller_step") or {}).items():
        rows.append([label, num(r.get("median_us")), num(r.get("p99_us")),
                     num(r.get("reference_median_us")), num(r.get("reference_p99_us")),
                     ratio(r.get("ratio_reference_over_default")),
                     num(_pct(r.get("shortcut_share"))) + " %"])  # fmt: skip
    out = _table(["`MPCDriver.act`, whole controller step", "median us", "p99 us",
                  "reference median us", "reference p99 us", "ratio", "QP shortcut taken"],
                 rows)  # fmt: skip
    out += ("\n\nReference: the same controller with qpOASES on every step and the time-varying "
            "Kalman filter, interleaved in the same run.")  # fmt: skip
    qp = sec.get("qp_solve_ms") or {}
    if qp:
        med = qp.get("qpoases_median")
        out += "\n\n" + _table(
            ["QP solve (every QP of a closed loop)", "median ms", "p99 ms", "ratio to qpOASES"],
            [["qpOASES, in the loop", num(med), num(qp.get("qpoases_p99")), "1.00x"],
             ["IPOPT, sparse multiple shooting", num(qp.get("ipopt_sparse_median")), "-",
              ratio(_ratio(qp.get("ipopt_sparse_median"), med))],
             ["IPOPT, condensed QP", num(qp.get("ipopt_condensed_median")), "-",
              ratio(_ratio(qp.get("ipopt_condensed_median"), med))]],
        )  # fmt: skip
    return out


def table_learned(sec: dict) -> str:
    inf = sec.get("inference") or {}
    rows = [[name, num(r.get("median_us")), num(r.get("p99_us")),
             ratio(r.get("ratio_sb3_over_this"))]
            for name, r in inf.items() if isinstance(r, dict) and "median_us" in r]  # fmt: skip
    out = _table(["`LearnedDriver` call, one observation", "median us", "p99 us",
                  "SB3 predict / this"], rows)  # fmt: skip
    par = inf.get("parity") or {}
    notes = []
    if inf.get("act_batch_per_car_us_n1024") is not None:
        notes.append(f"`act_batch` at N = 1024: {num(inf['act_batch_per_car_us_n1024'])} us "
                     "per car")  # fmt: skip
    if par:
        notes.append(
            f"Parity with SB3 `predict` (max abs action difference): "
            f"{_sci(par.get('max_abs_vs_sb3_predict_batch'))} batched, "
            f"{_sci(par.get('max_abs_vs_sb3_predict_single'))} one observation per call; "
            f"batch rows bitwise equal to single calls: "
            f"{'yes' if par.get('batch_rows_bitwise_equal') else 'no'}"
        )
    sd = sec.get("sdlp_ratio_learned_over_mpc") or {}
    if sd:
        notes.append("SDLP learned / MPC: " + ", ".join(f"{ratio(v)} ({k})"
                                                         for k, v in sd.items()))  # fmt: skip
    return out + "".join(f"\n\n{n}." for n in notes)


def table_campaign(sec: dict) -> str:
    what = "default campaign" if sec.get("campaign") in (None, "default") else sec["campaign"]
    if sec.get("runs"):
        what += f", {sec['runs']} runs"
    if sec.get("workers"):
        what += f", {sec['workers']} workers"
    rows = [
        ["batched, warm numba cache", num(sec.get("evaluate_s_batched_warm")),
         num(sec.get("process_s_batched_warm"))],
        ["one run at a time (reference), warm cache", num(sec.get("evaluate_s_per_run_warm")),
         num(sec.get("process_s_per_run_warm"))],
        ["batched, cold cache (fresh checkout)", num(sec.get("evaluate_s_batched_cold")),
         num(sec.get("process_s_batched_cold"))],
    ]  # fmt: skip
    out = _table([what, "`evaluate()` s", "whole process s"], rows)
    bits = []
    if sec.get("speedup_batched_vs_per_run") is not None:
        bits.append(f"batched / one at a time: {ratio(sec['speedup_batched_vs_per_run'])} faster")
    if sec.get("kernel_warmup_s_cold") is not None:
        bits.append(f"kernel compile in the parent on the cold cache: "
                    f"{num(sec['kernel_warmup_s_cold'])} s")  # fmt: skip
    return out + ("\n\n" + "; ".join(bits) + "." if bits else "")


def table_plant(sec: dict) -> str:
    rows = [
        ["one car, MF tyres (RK4 x2), us/step", num(sec.get("single_mf_us")), "-", "-", "-"],
        ["one car, linear tyres (exact ZOH), us/step", num(sec.get("single_linear_us")), "-",
         "-", "-"],
        ["10 s of one car, MF tyres, ms (reference: commonroad ST + odeint, 7 states)",
         num(sec.get("ours_10s_ms")), num(sec.get("commonroad_10s_ms")),
         ratio(_ratio(sec.get("commonroad_10s_ms"), sec.get("ours_10s_ms"))), "-"],
    ]  # fmt: skip
    for key, what in (("linear", "linear tyres (exact ZOH)"), ("mf", "MF tyres (RK4 x2)")):
        for load, how in (("idle", "idle"), ("load4", "beside two busy loops")):
            r = sec.get(f"{key}_{load}") or {}
            rows.append([
                f"N = 1024, {what}, {how}: parallel (reference: serial), M vehicle-steps/s",
                num(_scale(r.get("parallel"))), num(_scale(r.get("serial"))),
                ratio(r.get("ratio")), num(r.get("load_average"), 2),
            ])  # fmt: skip
    pol = sec.get("policy") or {}
    out = _table(["figure", "aerohandling", "reference", "ratio", "load average"], rows)
    if pol:
        out += (f"\n\nThreading policy: layer {pol.get('threading_layer')}, OpenMP wait "
                f"{pol.get('omp_wait_policy')}, parallel kernel from N = "
                f"{pol.get('min_parallel_n')} cars for MF tyres (the exact-ZOH linear plant "
                f"stays serial, as its rows above show it must), {pol.get('num_threads')} "
                "threads.")  # fmt: skip
    return out


def table_threading(sec: dict) -> str:
    ns = sec.get("n") or []
    rows = []
    for variant, by in (sec.get("variants") or {}).items():
        for load, res in by.items():
            for tyres in ("linear", "mf"):
                cells = [ratio(_get(res, tyres, str(n), "ratio")) for n in ns]
                loops = {"idle": "none", "load4": "two"}.get(load, load)
                rows.append([variant, loops, num(res.get("load_average"), 2), tyres, *cells])
    head = ["threading layer", "busy loops beside it", "load average at start", "tyres",
            *[f"N = {n}" for n in ns]]  # fmt: skip
    return ("Parallel / serial vehicle-steps/s (>= 1x: the parallel kernel wins; `omp`: numba's "
            "default spin-wait, `policy`: what `configure()` picks):\n\n"
            + _table(head, rows))  # fmt: skip


def table_compile(sec: dict) -> str:
    return _table(
        ["`compile_kernels()`, default campaign", "in the call s", "whole process s"],
        [["cold cache: compiles every kernel", num(sec.get("cold_s")),
          num(sec.get("cold_process_s"))],
         ["warm cache: checked current (what a campaign's parent pays)", num(sec.get("warm_s")),
          num(sec.get("warm_process_s"))],
         ["warm cache, no warm-up record: every kernel loaded", num(sec.get("warm_full_s")),
          num(sec.get("warm_full_process_s"))]],
    )  # fmt: skip


def _pct(v: Any) -> float | None:
    return None if v is None else 100.0 * float(v)


def _sci(v: Any) -> str:
    return "-" if v is None else f"{float(v):.1e}"


def _ratio(a: Any, b: Any) -> float | None:
    try:
        return float(a) / float(b)
    except (TypeError, ValueError, ZeroDivisionError):
        return None


def _scale(v: Any) -> float | None:
    return None if v is None else float(v) / 1e6


def _ident_independent(kind: str) -> Callable[[dict], str]:
    def table(sec: dict) -> str:
        from aerohandling.identification.bench_independent import format_confusion, format_kind

        summ = _get(sec, "kinds", kind)
        if not isinstance(summ, dict):
            raise MissingSection(kind)
        nl, va, sm = summ["nulls"], summ["validation"], summ["seconds_median"]
        d = sec.get("design") or {}
        size = "reduced" if d.get("reduced") or d.get("quick") else "full"
        ub = f"{nl['upper95']:.1%}" if nl.get("upper95") is not None else "-"
        worse = va["worse"] if va.get("held_out") else "n/a (0 held out)"
        tail = (
            f"{summ['trials']} trials ({size} design), {d.get('workers', '-')} workers. "
            f"False positives: {nl['false_positives']} of {nl['n']} nulls add an effect "
            f"(one-sided 95 % Clopper-Pearson upper bound {ub}). Accepted steps: "
            f"{va['accepted_steps']}, with a held-out value {va['held_out']}, worse on the "
            f"held-out free run {worse}, not held out {va['not_held_out']}. Median wall "
            f"time per trial: identify {num(sm.get('identify'))} s, generate "
            f"{num(sm.get('generate'))} s."
        )
        return format_kind(summ) + "\n\n" + format_confusion(summ) + "\n\n" + tail

    return table


def _ident_synth(kind: str) -> Callable[[dict], str]:
    def table(sec: dict) -> str:
        from aerohandling.identification.bench import format_confusion, format_table

        rows = _get(sec, "kinds", kind)
        if not isinstance(rows, dict):
            raise MissingSection(kind)
        return format_table(rows) + "\n\n" + format_confusion(rows)

    return table


def table_ident_cli(sec: dict) -> str:
    rows = [[f"`{k}`", f"{num(v)} s"] for k, v in (sec.get("commands") or {}).items()]
    return _table(["command (whole process, report included)",
                   f"wall time, median of {sec.get('repeats', '-')}"], rows)  # fmt: skip


def table_ident_roll_nulls(sec: dict) -> str:
    n, k = sec.get("nulls"), sec.get("adding_any_effect")
    if n is None or k is None:
        raise MissingSection("vehicle_roll_nulls")
    eff = ", ".join(f"{e} {c}" for e, c in (sec.get("effects") or {}).items()) or "-"
    rows = [[f"{n}", f"{k} of {n}", eff]]
    return _table(["vehicle nulls with the plant's body roll", "adding any effect",
                   "effects added (nulls naming each)"], rows)  # fmt: skip


#: identification tables: marker name -> (section of identification.json, renderer)
IDENT_TABLES: dict[str, tuple[str, Callable[[dict], str]]] = {
    **{f"ident_independent_{k}": ("independent", _ident_independent(k)) for k in IDENT_KINDS},
    **{f"ident_synth_{k}": ("synth", _ident_synth(k)) for k in IDENT_KINDS},
    "ident_cli": ("cli", table_ident_cli),
    "ident_roll_nulls": ("vehicle_roll_nulls", table_ident_roll_nulls),
}


TABLES: dict[str, Callable[[dict], str]] = {
    "env": table_env,
    "mpc": table_mpc,
    "learned_driver": table_learned,
    "campaign": table_campaign,
    "plant": table_plant,
    "threading": table_threading,
    "compile": table_compile,
}


def _verdicts_table(doc: dict) -> str:
    sys.path.insert(0, str(HERE))
    from bench_verdicts import markdown_table

    return markdown_table(doc)


def _inline(name: str, data: dict) -> str:
    section, *keys = name.split(".")
    sec = data.get(section)
    if sec is None:
        return "not measured yet"
    v = _get(sec, *keys)
    if v is None:
        return "not measured yet"
    last = keys[-1]
    if last == "load" or last.startswith("load_average"):
        return _load(sec.get("context")) if last == "load" else num(v, 2)
    if "ratio" in last:
        return ratio(v)
    for unit in ("us", "ms", "s"):  # evaluate_s_batched_warm, p99_us, ...
        if last.endswith(f"_{unit}") or f"_{unit}_" in last:
            return f"{num(v)} {unit}"
    if last.startswith("m_") and last.endswith("_per_s"):
        return num(v) + " M"
    return num(v)


def render_marker(
    name: str, data: dict, verdicts: dict | None, block: bool, ident: dict | None = None
) -> str:
    """The text between the markers of ``name``."""
    if not block:
        return _inline(name, data)
    if name == "verdicts":
        if not verdicts:
            return _missing(name)
        return _verdicts_table(verdicts)
    if name in IDENT_TABLES:
        section, fn = IDENT_TABLES[name]
        sec = (ident or {}).get(section)
        if not isinstance(sec, dict):
            return _missing(section, name)
        try:
            body = fn(sec)
        except MissingSection:
            return _missing(section, name)
        return body + "\n\n" + _caption(section, sec)
    if name not in TABLES:
        allowed = sorted([*TABLES, *IDENT_TABLES, "verdicts"])
        raise RenderError(f"unknown table {name!r}: allowed {allowed}")
    sec = data.get(name)
    if not isinstance(sec, dict):
        return _missing(name)
    return TABLES[name](sec) + "\n\n" + _caption(name, sec)


def _missing(name: str, table: str | None = None) -> str:
    what = f"`{name}`" + (f" (table `{table}`)" if table else "")
    return (f"*Not measured yet: `python benchmarks/{SOURCES.get(name, '?')}` records section "
            f"{what}, then `python benchmarks/render_tables.py` fills this table.*")  # fmt: skip


def _check_markers(path: Path, text: str) -> None:
    """Every opening marker closed, no nesting: else RenderError naming file and line."""
    open_name, open_line = None, 0
    for m in OPENING.finditer(text):
        line = text.count("\n", 0, m.start()) + 1
        closing, name = m.group(1) == "/", m.group(2)
        if not closing and open_name is not None:
            raise RenderError(f"{path}: line {line}: marker perf:{name} inside perf:{open_name} "
                              f"(line {open_line}), not closed before it")  # fmt: skip
        if closing and open_name != name:
            raise RenderError(f"{path}: line {line}: closing /perf:{name} without its opening "
                              "marker")  # fmt: skip
        open_name, open_line = (None, 0) if closing else (name, line)
    if open_name is not None:
        raise RenderError(f"{path}: line {open_line}: marker perf:{open_name} is never closed "
                          f"(<!-- /perf:{open_name} -->)")  # fmt: skip


def render_text(
    path: Path, text: str, data: dict, verdicts: dict | None, ident: dict | None = None
) -> str:
    _check_markers(path, text)

    def sub(m: re.Match) -> str:
        name, body = m.group(1), m.group(2)
        block = body.startswith("\n")
        if not block and "." not in name:
            raise RenderError(f"{path}: inline marker perf:{name} names a whole section; "
                              "put a table's markers on lines of their own, or name one "
                              "figure (section.key)")  # fmt: skip
        try:
            new = render_marker(name, data, verdicts, block, ident)
        except RenderError as err:
            raise RenderError(f"{path}: {err}") from None
        if block:
            new = "\n" + new + "\n"
        return f"<!-- perf:{name} -->{new}<!-- /perf:{name} -->"

    return MARKER.sub(sub, text)


def _read_json(path: Path) -> dict:
    if not path.exists():
        return {}
    try:
        doc = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as err:
        raise RenderError(f"{path}: not a readable JSON results file ({err})") from None
    if not isinstance(doc, dict):
        raise RenderError(f"{path}: expected a JSON object of sections, got {type(doc).__name__}")
    return doc


def doc_files(root: Path) -> list[Path]:
    return [p for p in [root / "README.md", *sorted((root / "docs").glob("*.md"))] if p.is_file()]


def run(
    root: Path, results: Path, verdicts: Path, check: bool, identification: Path | None = None
) -> list[Path]:
    """Render every doc file; returns those out of date (check) or rewritten."""
    from aerohandling.core.files import atomic_write_text

    data, vdoc = _read_json(results), _read_json(verdicts) or None
    ident = _read_json(identification) if identification is not None else {}
    new_texts = {}
    for path in doc_files(root):
        old = path.read_text(encoding="utf-8")
        new = render_text(path.relative_to(root), old, data, vdoc, ident)
        if new != old:
            new_texts[path] = new
    if not check:  # all rendered before anything is written: one bad marker writes nothing
        for path, new in new_texts.items():
            atomic_write_text(path, new)
    return list(new_texts)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="exit 1 when a file is out of date")
    ap.add_argument("--root", type=Path, default=ROOT, help="the checkout (README.md, docs/)")
    ap.add_argument("--results", type=Path, default=RESULTS)
    ap.add_argument("--verdicts", type=Path, default=VERDICTS)
    ap.add_argument("--identification", type=Path, default=IDENTIFICATION)
    args = ap.parse_args(argv)
    try:
        changed = run(args.root, args.results, args.verdicts, args.check, args.identification)
    except (RenderError, OSError) as err:
        print(f"render_tables: error: {err}", file=sys.stderr)
        return 2
    for p in changed:
        rel = p.relative_to(args.root)
        print(f"{rel}: out of date (run benchmarks/render_tables.py)" if args.check
              else f"{rel}: rewritten")  # fmt: skip
    if args.check and changed:
        return 1
    if not changed:
        print("all performance tables up to date")
    return 0


if __name__ == "__main__":
    sys.exit(main())
