"""The rating form shown after each run: the seed's attributes on SAE J1441's 1-10 scale.

SAE J1441 (Subjective Rating Scale for Vehicle Handling) is a unipolar, ten-point scale: 10
ideal, 1 totally deficient, 5 borderline; 6-10 desirable, 1-4 undesirable. The anchors shown
are its descriptors for control events (:data:`ANCHORS`). Higher is better for every
attribute here.

Input: Up / Down (or Tab) select an attribute; 1-9 set the rating, 0 sets 10; Left / Right
step it by one; Backspace clears it; Enter submits once every attribute is rated. With the
mouse: click a box to set a rating, click *Submit*. Escape or closing the window aborts the
session (the run just driven stays in the store, unrated).
"""

from __future__ import annotations

from typing import Any

import pygame

from aerohandling.envs.viewer import DIM, PANEL, TEXT, TextPainter, draw_panel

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


class RatingForm:
    """State and drawing of the form; ``handle`` returns True when the driver submits."""

    def __init__(self, attributes: list[str], size: tuple[int, int]) -> None:
        self.attributes = list(attributes)
        self.values: dict[str, int | None] = {a: None for a in self.attributes}
        self.selected = 0
        self.w, self.h = size
        self.top = 165
        self.row_h = min(100, (self.h - self.top - 90) // max(len(self.attributes), 1))
        self.box = min(52, (self.w - 360) // 11)
        self.left = self.w - 40 - 10 * (self.box + 6)

    # -- layout -------------------------------------------------------------------------------
    def box_rect(self, row: int, value: int) -> pygame.Rect:
        """Screen rectangle of the box for ``value`` in attribute ``row`` (for clicks)."""
        y = self.top + row * self.row_h + int(0.26 * self.row_h)
        height = min(self.box - 10, int(0.42 * self.row_h))
        return pygame.Rect(self.left + (value - 1) * (self.box + 6), y, self.box, height)

    def submit_rect(self) -> pygame.Rect:
        return pygame.Rect(self.w // 2 - 90, self.h - 70, 180, 44)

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
    def draw(self, surf, painter: TextPainter, title: str) -> None:
        surf.fill((32, 36, 44))
        draw_panel(surf, (20, 20, self.w - 40, self.h - 40), 160)
        painter.text(surf, title, (self.w / 2, 30), 34, TEXT, "midtop", True)
        painter.text(
            surf,
            "SAE J1441 scale: 10 ideal, 5 borderline, 1 not acceptable (higher is better)",
            (self.w / 2, 64),
            20,
            DIM,
            "midtop",
        )
        for v in SCALE:
            r = self.box_rect(0, v)
            painter.text(surf, str(v), (r.centerx, self.top - 34), 22, TEXT, "midbottom", True)
            if v in (1, 3, 5, 6, 8, 10):
                words = ANCHORS[v] if v != 1 else "not accept."
                painter.text(surf, words, (r.centerx, self.top - 12), 15, DIM, "midbottom")
        for lo, hi, band in BANDS:
            a, b = self.box_rect(0, lo), self.box_rect(0, hi)
            painter.text(surf, band, ((a.left + b.right) / 2, self.top - 58), 16, DIM, "midbottom")
        for row, attr in enumerate(self.attributes):
            name, hint = PROMPTS.get(attr, (attr, ""))
            y = self.top + row * self.row_h
            rh = self.row_h
            if row == self.selected:
                pygame.draw.rect(surf, SELECTED, (30, y + int(0.14 * rh), self.w - 60, rh - 8), 2)
            painter.text(surf, name, (44, y + int(0.36 * rh)), 26, TEXT, bold=True)
            painter.text(surf, hint, (44, y + int(0.74 * rh)), 17, DIM)
            for v in SCALE:
                r = self.box_rect(row, v)
                chosen = self.values[attr] == v
                pygame.draw.rect(surf, CHOSEN if chosen else BOX, r)
                painter.text(surf, str(v), r.center, 22, PANEL if chosen else TEXT, "center")
        s = self.submit_rect()
        pygame.draw.rect(surf, CHOSEN if self.complete else BOX, s)
        painter.text(surf, "Submit (Enter)", s.center, 24, PANEL if self.complete else DIM,
                     "center")  # fmt: skip
        painter.text(
            surf,
            "Up/Down select, 1-9 and 0 (=10) rate, Left/Right adjust, mouse click works too",
            (self.w / 2, self.h - 18),
            16,
            DIM,
            "midbottom",
        )
