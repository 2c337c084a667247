"""The rating form shown after each run: the seed's attributes on SAE J1441's 1-10 scale.

SAE J1441 (Subjective Rating Scale for Vehicle Handling) is a unipolar, ten-point scale: 10
ideal, 1 totally deficient, 5 borderline; 6-10 desirable, 1-4 undesirable. The anchors shown
are its descriptors for control events (:data:`ANCHORS`). Higher is better for every
attribute here.

Input: Up / Down (or Tab) select an attribute; 1-9 set the rating, 0 sets 10; Left / Right
step it by one; Backspace clears it; Enter submits once every attribute is rated. With the
mouse: click a box to set a rating, click *Submit*. Escape or closing the window ends the
session: the run just driven is already in the store and stays there without ratings.

Layout (:meth:`RatingForm.layout`): sizes are given for a 1024x640 window and scaled with
``aerohandling.envs.viewer.ui_scale``; every string is measured, so the title, the scale
header, the rows (name, prompt, ten boxes), the help lines and *Submit* never overlap and
stay inside the window at any size from ``MIN_SIZE`` (800x500) up.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import pygame

from aerohandling.envs.viewer import (
    DIM,
    PANEL,
    TEXT,
    Label,
    TextPainter,
    check_size,
    draw_panel,
    ui_scale,
)

SCALE = tuple(range(1, 11))
ANCHORS = {
    10: "excellent",
    9: "excellent",
    8: "good",
    7: "good",
    6: "fair",
    5: "borderline",
    4: "poor",
    3: "poor",
    2: "very poor",
    1: "not acceptable",
}
"""SAE J1441 descriptors (control events) per rating."""
BANDS = ((1, 4, "undesirable"), (5, 5, "borderline"), (6, 10, "desirable"))

PROMPTS = {
    "straight_line_stability": (
        "Straight-line stability",
        "holds its line with few corrections; little wander from wind and wake",
    ),
    "steering_effort": (
        "Steering effort around neutral",
        "the effort near centre and its build-up feel right; no tugging at the wheel",
    ),
    "yaw_response": (
        "Yaw response",
        "the car turns promptly and precisely when you steer",
    ),
    "linearity": (
        "Linearity",
        "the response grows in proportion to the steering; no surprises",
    ),
}

_DIGITS = {getattr(pygame, f"K_{i}"): i for i in range(1, 10)} | {pygame.K_0: 10}
_DIGITS |= {getattr(pygame, f"K_KP{i}"): i for i in range(1, 10)} | {pygame.K_KP0: 10}
SELECTED = (60, 120, 200)
CHOSEN = (240, 170, 40)
BOX = (70, 74, 82)


HELP = (
    "Up/Down or Tab: attribute",
    "1-9, 0 = 10: rate",
    "Left/Right: adjust",
    "Backspace: clear",
    "or click a box",
)
HELP_END = (
    "Enter or Submit: store the ratings",
    "Esc: end the session (this run stays stored, without ratings)",
)


@dataclass
class FormLayout:
    """Where the form goes (:meth:`RatingForm.layout`).

    ``widgets``: name -> rectangle, none overlapping, all inside the window (``box:ROW:V``
    the rating boxes, ``name:ROW`` / ``hint:ROW`` a row's texts, ``submit``, ``help:I``, the
    title and the scale header); ``labels``: every string drawn (those in a box or on Submit
    are drawn each frame with the state's colours); ``rows``: each row's frame, drawn around
    the selected one (it holds its row's widgets and no other's); ``panel``: the backdrop.
    """

    widgets: dict[str, pygame.Rect]
    labels: dict[str, Label]
    rows: list[pygame.Rect]
    panel: pygame.Rect


class RatingForm:
    """State and drawing of the form; ``handle`` returns True when the driver submits."""

    def __init__(
        self,
        attributes: list[str],
        size: tuple[int, int],
        title: str = "Rate the run",
        painter: TextPainter | None = None,
    ) -> None:
        if not attributes:
            raise ValueError("the rating form needs at least one attribute")
        self.attributes = list(attributes)
        self.values: dict[str, int | None] = {a: None for a in self.attributes}
        self.selected = 0
        self.w, self.h = check_size(size)
        self.title = title
        self.painter = painter or TextPainter()
        self.lay = self.layout()

    # -- layout -------------------------------------------------------------------------------
    def layout(self) -> FormLayout:
        """Measure every string and place it (the module docstring); ValueError if the rows
        cannot fit (more attributes than the window has room for)."""
        p, w, h = self.painter, self.w, self.h
        u = ui_scale((w, h))

        def fs(size: float) -> int:
            return max(10, round(size * u))

        def px(v: float) -> int:
            return round(v * u)

        wid: dict[str, pygame.Rect] = {}
        labels: dict[str, Label] = {}

        def put(name: str, label: Label) -> Label:
            wid[name] = label.rect
            labels[name] = label
            return label

        m, pad = px(20), px(24)  # panel margin, inner padding
        panel = pygame.Rect(m, m, w - 2 * m, h - 2 * m)
        x0, x1 = panel.left + pad, panel.right - pad  # content columns
        # the title and the scale line
        size = fs(34)
        title = p.fit(self.title, size, x1 - x0, True)
        y = put("title", p.place(title, (w / 2, panel.top + px(8)), size, TEXT, "midtop", True))
        y = y.rect.bottom + px(6)
        size = fs(20)
        sub = "SAE J1441 scale: 10 ideal, 5 borderline, 1 not acceptable (higher is better)"
        y = put("subtitle", p.place(p.fit(sub, size, x1 - x0), (w / 2, y), size, DIM, "midtop"))
        y = y.rect.bottom + px(16)
        # the box grid, right-aligned, at most 58 % of the content width
        gap = max(4, px(6))
        box = min(px(52), int(0.58 * (x1 - x0) / 10) - gap)
        box_h = min(px(40), box)
        self.left = x1 - 10 * box - 9 * gap
        self.pitch = box + gap
        self.box, self.box_h = box, box_h
        # the scale header: bands, numbers, anchors
        band_size, num_size, anchor_size = fs(16), fs(22), fs(15)
        for lo, hi, band in BANDS:
            cx = (self._col(lo).left + self._col(hi).right) / 2
            put(f"band:{band}", p.place(band, (cx, y), band_size, DIM, "midtop"))
        y += p.line_height(band_size) + px(3)
        num_h = p.line_height(num_size, True)
        for v in SCALE:
            cx = self._col(v).centerx
            put(f"number:{v}", p.place(str(v), (cx, y), num_size, TEXT, "midtop", True))
            if v in (1, 3, 5, 6, 8, 10):
                words = ANCHORS[v] if v != 1 else "not accept."
                put(f"anchor:{v}", p.place(words, (cx, y + num_h + px(2)), anchor_size, DIM,
                                           "midtop"))  # fmt: skip
        header_bottom = y + num_h + px(2) + p.line_height(anchor_size)
        # the footer: help lines left, Submit right (aligned with the boxes)
        sub_w, sub_h = max(px(200), box * 3), px(44)
        submit = pygame.Rect(x1 - sub_w, panel.bottom - px(12) - sub_h, sub_w, sub_h)
        wid["submit"] = submit
        size = fs(24)
        labels["submit"] = p.place("Submit (Enter)", submit.center, size, TEXT, "center")
        size = fs(16)
        room = submit.left - px(16) - x0
        help_lines = p.wrap("   ".join(HELP), size, room, sep="   ")
        help_lines += p.wrap("   ".join(HELP_END), size, room, sep="   ")
        bottom = submit.bottom  # stacked upwards from Submit's bottom edge
        for i in reversed(range(len(help_lines))):
            bottom = put(f"help:{i}", p.place(help_lines[i], (x0, bottom), size, DIM,
                                              "bottomleft")).rect.top  # fmt: skip
        footer_top = min(submit.top, bottom)
        # the rows, evenly in what is left (at most 110 px each at 1024x640)
        name_size, hint_size = fs(26), fs(17)
        name_h, hint_h = p.line_height(name_size, True), p.line_height(hint_size)
        inner = px(6)  # frame to content
        need = 2 * inner + max(box_h, name_h) + px(4) + hint_h
        n = len(self.attributes)
        space = footer_top - px(8) - (header_bottom + px(8))
        if space < n * need:
            raise ValueError(
                f"a {w}x{h} window has room for {max(space // need, 0)} rated attributes, "
                f"not {n}; use a larger --size"
            )
        rh = min(space // n, px(110))
        y0 = header_bottom + px(8) + (space - n * rh) // 2
        self.row_top, self.row_h = y0, rh
        rows = []
        name_room = self.left - px(16) - x0
        for row, attr in enumerate(self.attributes):
            name, hint = PROMPTS.get(attr, (attr, ""))
            frame = pygame.Rect(panel.left + px(8), y0 + row * rh + 2, panel.width - px(16), rh - 4)
            rows.append(frame)
            top = frame.top + (frame.height - need) // 2 + inner  # content centred in the row
            line_h = max(box_h, name_h)
            cy = top + line_h / 2
            put(f"name:{row}", p.place(p.fit(name, name_size, name_room, True), (x0, cy),
                                       name_size, TEXT, "midleft", True))  # fmt: skip
            if hint:
                put(f"hint:{row}", p.place(p.fit(hint, hint_size, x1 - x0),
                                           (x0, top + line_h + px(4)), hint_size, DIM))  # fmt: skip
            for v in SCALE:
                r = pygame.Rect(self._col(v).left, round(cy - box_h / 2), box, box_h)
                wid[f"box:{row}:{v}"] = r
                labels[f"box:{row}:{v}"] = p.place(str(v), r.center, num_size, TEXT, "center")
        return FormLayout(wid, labels, rows, panel)

    def _col(self, value: int) -> pygame.Rect:
        """The horizontal extent of the boxes of ``value`` (y and height are meaningless)."""
        return pygame.Rect(self.left + (value - 1) * self.pitch, 0, self.box, 1)

    def box_rect(self, row: int, value: int) -> pygame.Rect:
        """Screen rectangle of the box for ``value`` in attribute ``row`` (for clicks)."""
        return self.lay.widgets[f"box:{row}:{value}"]

    def submit_rect(self) -> pygame.Rect:
        return self.lay.widgets["submit"]

    @property
    def complete(self) -> bool:
        return all(v is not None for v in self.values.values())

    def result(self) -> dict[str, float]:
        if not self.complete:
            raise ValueError("not every attribute is rated")
        return {a: float(v) for a, v in self.values.items() if v is not None}

    # -- input --------------------------------------------------------------------------------
    def handle(self, event: Any) -> bool:
        a = self.attributes[self.selected]
        if event.type == pygame.KEYDOWN:
            k = event.key
            if k in (pygame.K_DOWN, pygame.K_TAB):
                self.selected = (self.selected + 1) % len(self.attributes)
            elif k == pygame.K_UP:
                self.selected = (self.selected - 1) % len(self.attributes)
            elif k in _DIGITS:
                self.values[a] = _DIGITS[k]
                if self.selected < len(self.attributes) - 1:
                    self.selected += 1
            elif k in (pygame.K_LEFT, pygame.K_RIGHT):
                step = 1 if k == pygame.K_RIGHT else -1
                v = self.values[a]
                self.values[a] = min(10, max(1, (5 if v is None else v + step)))
            elif k in (pygame.K_BACKSPACE, pygame.K_DELETE):
                self.values[a] = None
            elif k in (pygame.K_RETURN, pygame.K_KP_ENTER):
                return self.complete
        elif event.type == pygame.MOUSEBUTTONDOWN and getattr(event, "button", 1) == 1:
            pos = event.pos
            for row, attr in enumerate(self.attributes):
                for v in SCALE:
                    if self.box_rect(row, v).collidepoint(pos):
                        self.values[attr] = v
                        self.selected = row
                        return False
            if self.submit_rect().collidepoint(pos):
                return self.complete
        return False

    # -- drawing ------------------------------------------------------------------------------
    def draw(self, surf) -> None:
        lay, p = self.lay, self.painter
        surf.fill((32, 36, 44))
        draw_panel(surf, lay.panel, 160)
        frame = lay.rows[self.selected]
        pygame.draw.rect(surf, SELECTED, frame, 2)
        for name, label in lay.labels.items():
            if name.startswith("box:"):
                _, row, v = name.split(":")
                chosen = self.values[self.attributes[int(row)]] == int(v)
                pygame.draw.rect(surf, CHOSEN if chosen else BOX, lay.widgets[name])
                p.draw(surf, replace(label, color=PANEL if chosen else TEXT))
            elif name == "submit":
                pygame.draw.rect(surf, CHOSEN if self.complete else BOX, lay.widgets[name])
                p.draw(surf, replace(label, color=PANEL if self.complete else DIM))
            else:
                p.draw(surf, label)
