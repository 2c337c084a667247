"""HTML reports: one page layout, one table macro, one figure embedding.

Every HTML report of the package (the evaluation report, the ratings report, the
identification report, the paper) describes its page as data, a :class:`Page` of
:class:`Section` s holding :class:`Text`, :class:`Items`, :class:`Table` and :class:`Figure`
blocks, and :func:`render_page` renders it with the Jinja2 templates in
``aerohandling/core/templates/`` (autoescaped: text from files and campaign names cannot
inject markup). Pages are self-contained: figures are inline PNG data URIs, no script, no
external style sheet, font or URL.

Numbers are formatted here, once: :func:`fmt_num` (4 significant digits; NaN, inf and None
print as an en dash, never as ``nan``), :func:`fmt_p` (p-values: below :data:`P_FLOOR`
prints ``< 1e-16`` rather than a ``0`` that the float has rounded to) and :func:`fmt_ci`.
"""

from __future__ import annotations

import base64
import io
import math
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

P_FLOOR = 1e-16
"""Smallest p-value printed as a number: double-precision tail probabilities computed as
1 - cdf lose every digit below about 1e-16 (the float's epsilon), so smaller ones print as
``< 1e-16``."""

DPI = 100
"""Pixels per inch of report figures: a 10-inch figure fills the 1000-pixel page column at
100 % zoom, so the 9-10 pt text of matplotlib's defaults reads at its nominal size."""

MISSING = "\u2013"  # en dash: a value that is undefined (None, NaN) or not applicable


# -- number formatting --------------------------------------------------------------------
def _finite(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def fmt_num(v: Any, spec: str = ".4g", unit: str = "") -> str:
    """``v`` formatted with ``spec`` (and `` unit``); an en dash for None/NaN/inf."""
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return MISSING
    if isinstance(v, bool) or not isinstance(v, int | float):
        return str(v)
    s = format(v, spec)
    if re.fullmatch(r"[+-]?0(\.0*)?( ?%)?", s.strip()):  # no '-0.0' or '+0.0'
        s = s.replace("-", "").replace("+", "")
    return f"{s}\u00a0{unit}" if unit and unit not in ("-", "1") else s


def fmt_pct(v: Any, spec: str = "+.1f") -> str:
    """A fraction as a signed percentage: 0.123 -> '+12.3 %'."""
    return MISSING if not _finite(v) else fmt_num(100.0 * v, spec) + "\u00a0%"


def fmt_ci(lo: Any, hi: Any, spec: str = ".4g", unit: str = "", pct: bool = False) -> str:
    """A confidence interval as ``[lo, hi]`` (en dash when either end is undefined)."""
    if not (_finite(lo) and _finite(hi)):
        return MISSING
    if pct:
        return f"[{fmt_num(100.0 * lo, spec)},\u00a0{fmt_num(100.0 * hi, spec)}]\u00a0%"
    s = f"[{fmt_num(lo, spec)},\u00a0{fmt_num(hi, spec)}]"
    return f"{s}\u00a0{unit}" if unit and unit not in ("-", "1") else s


def fmt_p(p: Any) -> str:
    """A p-value: 3 significant digits; below :data:`P_FLOOR` ``< 1e-16``; None/NaN a dash."""
    if not _finite(p):
        return MISSING
    if p < P_FLOOR:
        return f"< {P_FLOOR:.0e}"
    return f"{p:.3g}"


# -- page blocks --------------------------------------------------------------------------
@dataclass(frozen=True)
class Cell:
    """One table cell: its text (a newline breaks the line), a CSS class (``improved``,
    ``worse``, ...) and whether it is a number (right-aligned, tabular figures)."""

    text: str
    cls: str = ""
    num: bool = False


@dataclass(frozen=True)
class Text:
    """A paragraph; ``cls`` ``note`` (small, grey) or ``banner`` (a framed notice)."""

    text: str
    cls: str = ""
    kind: str = field(default="text", init=False)


@dataclass(frozen=True)
class Items:
    """A bulleted list."""

    items: tuple[str, ...]
    kind: str = field(default="items", init=False)


@dataclass(frozen=True)
class Table:
    """A table with one header row; ``row_classes`` colour whole rows."""

    head: tuple[str, ...]
    rows: tuple[tuple[Cell, ...], ...]
    caption: str = ""
    row_classes: tuple[str, ...] = ()
    kind: str = field(default="table", init=False)


@dataclass(frozen=True)
class Figure:
    """An inline PNG (``uri`` a ``data:image/png;base64`` URI) with alt text and caption."""

    uri: str
    alt: str
    caption: str = ""
    kind: str = field(default="figure", init=False)


Block = Text | Items | Table | Figure


@dataclass
class Section:
    title: str
    blocks: list[Block] = field(default_factory=list)

    @property
    def anchor(self) -> str:
        return re.sub(r"[^a-z0-9]+", "-", self.title.lower()).strip("-") or "section"

    def add(self, *blocks: Block | None) -> Section:
        self.blocks.extend(b for b in blocks if b is not None)
        return self


@dataclass
class Page:
    """A report page: title, lead blocks under it (description, facts, a banner), sections.
    ``toc`` lists the sections at the top."""

    title: str
    lead: list[Block] = field(default_factory=list)
    sections: list[Section] = field(default_factory=list)
    toc: bool = True

    def section(self, title: str, *blocks: Block | None) -> Section:
        s = Section(title).add(*blocks)
        self.sections.append(s)
        return s


def cell(v: Any, cls: str = "") -> Cell:
    """A table cell from a value: numbers formatted by :func:`fmt_num` and right-aligned,
    None/NaN as an en dash, a :class:`Cell` as it is."""
    if isinstance(v, Cell):
        return v
    if isinstance(v, bool):
        return Cell("yes" if v else "no", cls)
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return Cell(MISSING, cls, True)
    if isinstance(v, int | float):
        return Cell(fmt_num(v), cls, True)
    return Cell(str(v), cls)


def num(text: str, cls: str = "") -> Cell:
    """A preformatted number (right-aligned)."""
    return Cell(text, cls, True)


def table(
    head: Sequence[str],
    rows: Iterable[Sequence[Any]],
    caption: str = "",
    row_classes: Sequence[str | None] | None = None,
) -> Table:
    """A :class:`Table`; every cell goes through :func:`cell`."""
    body = tuple(tuple(cell(v) for v in r) for r in rows)
    for i, r in enumerate(body):
        if len(r) != len(head):
            raise ValueError(f"table row {i} has {len(r)} cells for {len(head)} columns")
    return Table(tuple(head), body, caption, tuple(c or "" for c in (row_classes or ())))


# -- figures ------------------------------------------------------------------------------
def new_figure(w: float = 10.0, h: float = 3.6):
    """A matplotlib figure of ``w`` x ``h`` inches on the Agg canvas (no pyplot, so no global
    figure manager and no GUI backend), with constrained layout so that labels, titles and
    legends of neighbouring subplots do not overlap."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure as MplFigure

    fig = MplFigure(figsize=(w, h), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def grid_figure(
    w: float, h: float, nrows: int, ncols: int, *, left: float = 0.85, gap: float = 0.9
):
    """(figure, axes[nrows][ncols]) of ``w`` x ``h`` inches with fixed margins instead of
    constrained layout: margins and gaps in inches (``left`` for the y label and tick labels,
    ``gap`` between panels for the neighbour's labels and a title). Constrained layout
    measures every tick label on every draw (about 0.4 s per figure of 4-6 panels, most of an
    identification report's figure time); a grid of panels with labels of ordinary length
    needs no measurement."""
    fig = new_figure(w, h)
    fig.set_layout_engine(None)
    right, bottom, top = 0.25, 0.6, 0.45
    axes = fig.subplots(nrows, ncols, squeeze=False)
    aw = (w - left - right - gap * (ncols - 1)) / ncols
    ah = (h - bottom - top - gap * (nrows - 1)) / nrows
    fig.subplots_adjust(
        left=left / w,
        right=1 - right / w,
        bottom=bottom / h,
        top=1 - top / h,
        wspace=gap / max(aw, 0.1),
        hspace=gap / max(ah, 0.1),
    )
    return fig, axes


def png_bytes(fig) -> bytes:
    """The figure as PNG bytes (no time stamp in the metadata: same figure, same bytes)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI, metadata={"Software": None})
    return buf.getvalue()


def data_uri(png: bytes) -> str:
    if not png.startswith(b"\x89PNG\r\n\x1a\n"):
        raise ValueError("not a PNG image (the PNG signature is missing)")
    return "data:image/png;base64," + base64.b64encode(png).decode("ascii")


def figure(fig_or_png: Any, alt: str, caption: str = "") -> Figure:
    """A :class:`Figure` block from a matplotlib figure or PNG bytes. ``alt`` says what the
    figure shows (axes and their units); ``caption`` how it was computed."""
    png = fig_or_png if isinstance(fig_or_png, bytes) else png_bytes(fig_or_png)
    if not alt:
        raise ValueError("a report figure needs alt text")
    return Figure(data_uri(png), alt, caption)


# -- rendering ----------------------------------------------------------------------------
@lru_cache(maxsize=1)
def _env():
    from jinja2 import Environment, PackageLoader, StrictUndefined

    return Environment(
        loader=PackageLoader("aerohandling.core", "templates"),
        autoescape=True,
        undefined=StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
    )


def render_page(page: Page) -> str:
    """The page as a self-contained HTML document."""
    anchors: dict[str, int] = {}
    ids = []
    for s in page.sections:  # unique section ids for the table of contents
        a = s.anchor
        anchors[a] = anchors.get(a, 0) + 1
        ids.append(a if anchors[a] == 1 else f"{a}-{anchors[a]}")
    return _env().get_template("page.html.j2").render(page=page, ids=ids)


__all__ = [
    "DPI",
    "MISSING",
    "P_FLOOR",
    "Cell",
    "Figure",
    "Items",
    "Page",
    "Section",
    "Table",
    "Text",
    "cell",
    "data_uri",
    "figure",
    "fmt_ci",
    "fmt_num",
    "fmt_p",
    "fmt_pct",
    "new_figure",
    "num",
    "png_bytes",
    "render_page",
    "table",
]
