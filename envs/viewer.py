"""Real-time pygame drawing of a lane-keeping car: the driver's view, a top view, a HUD.

This module only draws (no events, no timing); ``aerohandling.evaluation.hil`` owns the window and
the loop. :class:`DriverView` paints, on a pygame ``Surface``:

- the driver's view: the lane ahead in perspective from the driver's eye (pin-hole camera,
  horizontal field of view ``fov_deg``, eye ``eye_height`` above the road), computed from the
  lane's own preview geometry (``Lane.preview_offset``, small angles) so curves, the car's
  offset and heading appear as the plant has them; sky, horizon, the driven lane with a solid
  right edge line and a dashed divider (6 m dash, 12 m gap), a second lane to the left,
  delineator posts every 50 m (the motion cue), the bonnet;
- a small top view (inset, not to scale: lateral 18 px/m, longitudinal 3.5 px/m, so small
  offsets and heading errors are visible);
- the HUD: label and progress, speed read-out, steering-wheel angle (a wheel icon; with a
  joystick a ghost mark at the target), and the steering-wheel torque the model computes as a
  bar (pygame has no force feedback), positive (left, anticlockwise) to the left.

Layout: every size and margin is given for the 1024x640 window and scaled by
:func:`ui_scale` (the smaller of width / 1024 and height / 640), so a larger window shows the
same picture, larger; :data:`MIN_SIZE` is the smallest window the layout fits.
:meth:`DriverView.hud_layout` places the HUD (the drawing uses it; the tests check that no
two widgets overlap and all lie inside the window).

Every string drawn goes through :class:`TextPainter`, which keeps a log of them, so tests can
check that a blind session never shows a configuration name.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pygame

from aerohandling.vehicle import plant as pl

if TYPE_CHECKING:
    from .lane_keep import LaneKeepCore

SKY = (142, 182, 222)
SKY_HIGH = (96, 140, 196)
GRASS = (86, 124, 64)
ASPHALT = (88, 90, 94)
SHOULDER = (104, 104, 100)
MARK = (236, 236, 230)
POST = (240, 240, 240)
POST_BAND = (30, 30, 30)
BONNET = (36, 52, 78)
TEXT = (250, 250, 250)
DIM = (190, 190, 190)
WARN = (230, 60, 50)
PANEL = (20, 24, 30)

MIN_SIZE = (800, 500)  # px: the smallest window the HUD and the rating form fit
REF_SIZE = (1024, 640)  # px: the window the sizes are given for


def ui_scale(size: tuple[int, int]) -> float:
    """Scale of text and HUD widgets for a window of ``size``: 1 at 1024x640."""
    return min(size[0] / REF_SIZE[0], size[1] / REF_SIZE[1])


def check_size(size: tuple[int, int]) -> tuple[int, int]:
    """``size`` as ints; ValueError below :data:`MIN_SIZE`."""
    w, h = int(size[0]), int(size[1])
    if w < MIN_SIZE[0] or h < MIN_SIZE[1]:
        raise ValueError(f"the window must be at least {MIN_SIZE[0]}x{MIN_SIZE[1]} px, got {w}x{h}")
    return w, h


class TextPainter:
    """Cached text rendering with a log of every string shown."""

    def __init__(self, cache_size: int = 512) -> None:
        if not pygame.font.get_init():
            pygame.font.init()
        self._fonts: dict[tuple[int, bool], Any] = {}
        self._cache: OrderedDict = OrderedDict()
        self._cache_size = cache_size
        self._sizes: dict[tuple[str, int, bool], tuple[int, int]] = {}
        self.log: set[str] = set()

    def font(self, size: int, bold: bool = False):
        key = (size, bold)
        if key not in self._fonts:
            f = pygame.font.Font(None, size)
            f.set_bold(bold)
            self._fonts[key] = f
        return self._fonts[key]

    def render(self, text: str, size: int, color=TEXT, bold: bool = False):
        self.log.add(text)
        key = (text, size, color, bold)
        img = self._cache.get(key)
        if img is None:
            img = self.font(size, bold).render(text, True, color)
            self._cache[key] = img
            while len(self._cache) > self._cache_size:
                self._cache.popitem(last=False)
        else:
            self._cache.move_to_end(key)
        return img

    def place(
        self,
        text: str,
        pos: tuple[float, float],
        size: int = 22,
        color=TEXT,
        anchor: str = "topleft",
        bold: bool = False,
    ) -> Label:
        """``text`` placed with its ``anchor`` (a pygame.Rect attribute) at ``pos``, measured
        but not drawn (:meth:`draw` draws it): layouts place everything first, then check."""
        w, h = self.size(text, size, bold)
        rect = pygame.Rect(0, 0, w, h)
        setattr(rect, anchor, (int(round(pos[0])), int(round(pos[1]))))
        return Label(text, size, color, bold, rect)

    def draw(self, surf, label: Label):
        """Draw a placed :class:`Label`; its rect."""
        img = self.render(label.text, label.size, label.color, label.bold)
        surf.blit(img, label.rect)
        return label.rect

    def size(self, text: str, size: int, bold: bool = False) -> tuple[int, int]:
        """(width, height) of ``text`` drawn, px; cached (the HUD measures every frame)."""
        key = (text, size, bold)
        wh = self._sizes.get(key)
        if wh is None:
            if len(self._sizes) >= self._cache_size:
                self._sizes.clear()
            wh = self._sizes[key] = self.font(size, bold).size(text)
        return wh

    def fit(self, text: str, size: int, width: int, bold: bool = False) -> str:
        """``text``, shortened with "..." if it is wider than ``width`` px."""
        font = self.font(size, bold)
        if self.size(text, size, bold)[0] <= width:
            return text
        while text and font.size(text + "...")[0] > width:
            text = text[:-1]
        return text.rstrip() + "..."

    def wrap(
        self, text: str, size: int, width: int, bold: bool = False, sep: str = " "
    ) -> list[str]:
        """``text`` broken at ``sep`` into lines no wider than ``width`` px (a piece wider than
        that alone is shortened with :meth:`fit`)."""
        font = self.font(size, bold)
        lines: list[str] = []
        for part in text.split(sep):
            joined = f"{lines[-1]}{sep}{part}" if lines else part
            if lines and font.size(joined)[0] <= width:
                lines[-1] = joined
            else:
                lines.append(self.fit(part, size, width, bold))
        return lines

    def line_height(self, size: int, bold: bool = False) -> int:
        """Height of a line of text (the rendered height, which can exceed the font's
        line spacing)."""
        font = self.font(size, bold)
        return max(font.get_linesize(), font.get_height(), font.size("Ag|()[]y,")[1])


@dataclass(frozen=True)
class Label:
    """A string placed on the screen: what :meth:`TextPainter.draw` blits, and where."""

    text: str
    size: int
    color: tuple[int, int, int]
    bold: bool
    rect: pygame.Rect


@dataclass
class Hud:
    """What the HUD shows; nothing in it may name the configuration in a blind session."""

    label: str = ""
    progress: str = ""  # e.g. "run 2 of 4"
    time: float = 0.0
    duration: float = 0.0
    speed_kmh: float = 0.0
    torque: float = 0.0  # N m, steering-wheel torque (left +)
    torque_full_scale: float = 8.0
    wheel_angle: float = 0.0  # rad (left +)
    target_angle: float | None = None  # rad, the joystick's target
    lane_departure: bool = False
    message: str = ""  # shown centred on a panel; "\n" breaks lines, long lines wrap


@dataclass
class HudLayout:
    """Where the HUD goes in one frame (:meth:`DriverView.hud_layout`).

    ``widgets``: name -> the rectangle the widget covers (no two overlap, all inside the
    window; "lane" is reserved even while the warning is off); ``labels``: the strings drawn;
    ``chips``: the dark backdrops drawn under the text over the sky (status, speed, LANE);
    the shapes: the top view's panel and caption strip, the wheel (centre x, y, radius), the
    torque bar, the message panel (None without a message).
    """

    widgets: dict[str, pygame.Rect]
    labels: list[Label]
    chips: list[pygame.Rect]  # translucent backdrops of the text over the sky
    top_view: pygame.Rect | None
    caption: pygame.Rect | None
    wheel: tuple[float, float, float]
    bar: pygame.Rect
    message: pygame.Rect | None


class DriverView:
    """Draws the scene for car 0 of a :class:`~aerohandling.envs.lane_keep.LaneKeepCore`."""

    def __init__(
        self,
        size: tuple[int, int],
        fov_deg: float = 55.0,
        eye_height: float = 1.2,
        eye_lateral: float = 0.0,
        top_view: bool = True,
        painter: TextPainter | None = None,
    ) -> None:
        if not 10.0 <= fov_deg <= 150.0:
            raise ValueError(f"fov_deg must be in [10, 150], got {fov_deg}")
        if not eye_height > 0:
            raise ValueError(f"eye_height must be > 0, got {eye_height}")
        self.w, self.h = check_size(size)
        self.u = ui_scale((self.w, self.h))
        self.f = 0.5 * self.w / math.tan(math.radians(fov_deg) / 2)
        self.eye_height = float(eye_height)
        self.eye_lateral = float(eye_lateral)
        self.top_view = top_view
        self.horizon = 0.42 * self.h
        self.painter = painter or TextPainter()
        self._chips: dict[tuple[int, int], Any] = {}
        d_near = self.f * self.eye_height / (self.h - self.horizon)
        self.d = np.geomspace(0.9 * d_near, 400.0, 28)
        self._y_list = self._sy(self.d).tolist()

    # -- projection ---------------------------------------------------------------------------
    def _sx(self, lat: np.ndarray, d: np.ndarray) -> np.ndarray:
        return 0.5 * self.w - self.f * (lat - self.eye_lateral) / d

    def _sy(self, d: np.ndarray) -> np.ndarray:
        return self.horizon + self.f * self.eye_height / d

    # -- drawing ------------------------------------------------------------------------------
    def draw(self, surf, core: LaneKeepCore, hud: Hud) -> None:
        x = core.plant.x[0]
        s = float(core.s[0])
        lay = self.hud_layout(hud)
        self._scene(surf, core, s, float(x[pl.Y]), float(x[pl.PSI]))
        self._bonnet(surf)
        if lay.top_view is not None:
            self._top(surf, core, s, float(x[pl.Y]), float(x[pl.PSI]), lay)
        self._hud(surf, hud, lay)

    def _scene(self, surf, core: LaneKeepCore, s: float, y: float, psi: float) -> None:
        w, h, hz = self.w, self.h, self.horizon
        surf.fill(SKY_HIGH, (0, 0, w, int(hz * 0.5)))
        surf.fill(SKY, (0, int(hz * 0.5), w, int(hz) - int(hz * 0.5) + 1))
        surf.fill(GRASS, (0, int(hz), w, h - int(hz)))
        lw = core.cfg.lane_width
        d = self.d
        c = core.lane.preview_offset(np.array([s]), np.array([y]), np.array([psi]), d)[0]
        # lateral offsets (lane frame, left +) of every band edge, projected at once
        r_edge, l_edge = -0.5 * lw, 1.5 * lw
        edges = np.array([r_edge - 2.5, l_edge + 0.8, r_edge, l_edge,
                          r_edge - 0.1, r_edge + 0.1, l_edge - 0.1, l_edge + 0.1])  # fmt: skip
        xs = (0.5 * w - self.f * (c[None, :] + edges[:, None] - self.eye_lateral) / d).tolist()
        ys = self._y_list
        ys_rev = ys[::-1]
        for (i, j), color in (((0, 1), SHOULDER), ((2, 3), ASPHALT), ((4, 5), MARK),
                              ((6, 7), MARK)):  # fmt: skip
            pts = list(zip(xs[j], ys, strict=True)) + list(zip(xs[i][::-1], ys_rev, strict=True))
            pygame.draw.polygon(surf, color, pts)
        # dashed divider: 6 m dash, 12 m gap, fixed to the road
        d0, d1 = float(d[0]), 220.0
        k = np.arange(math.floor((s + d0) / 18.0), math.ceil((s + d1) / 18.0) + 1)
        a = np.maximum(k * 18.0 - s, d0)
        b = np.minimum(k * 18.0 + 6.0 - s, d1)
        keep = b > a
        if keep.any():
            dd = np.concatenate([a[keep], b[keep]])
            cc = np.interp(dd, d, c)
            xl = self._sx(cc + 0.5 * lw + 0.075, dd).tolist()
            xr = self._sx(cc + 0.5 * lw - 0.075, dd).tolist()
            yy = self._sy(dd).tolist()
            m = int(keep.sum())
            for q in range(m):
                r = q + m
                pygame.draw.polygon(
                    surf, MARK, [(xl[q], yy[q]), (xl[r], yy[r]), (xr[r], yy[r]), (xr[q], yy[q])]
                )
        # delineator posts, right side, every 50 m
        k = np.arange(math.floor((s + d0) / 50.0), math.ceil((s + 300.0) / 50.0) + 1)
        dk = k * 50.0 - s
        dk = dk[dk >= d0]
        if dk.size:
            px = self._sx(np.interp(dk, d, c) - 0.5 * lw - 2.8, dk).tolist()
            base = self._sy(dk)
            top = (base - self.f * 1.0 / dk).tolist()
            band0 = (base - 0.8 * self.f / dk).tolist()
            band1 = (base - 0.65 * self.f / dk).tolist()
            width = np.maximum(1, (self.f * 0.12 / dk).astype(int)).tolist()
            for q, (xq, bq) in enumerate(zip(px, base.tolist(), strict=True)):
                pygame.draw.line(surf, POST, (xq, bq), (xq, top[q]), width[q])
                pygame.draw.line(surf, POST_BAND, (xq, band0[q]), (xq, band1[q]), width[q])

    def _bonnet(self, surf) -> None:
        w, h = self.w, self.h
        pts = [(0, h), (0, 0.95 * h), (0.18 * w, 0.91 * h), (0.82 * w, 0.91 * h), (w, 0.95 * h),
               (w, h)]  # fmt: skip
        pygame.draw.polygon(surf, BONNET, pts)

    def _top(self, surf, core: LaneKeepCore, s: float, y: float, psi: float,
             lay: HudLayout) -> None:  # fmt: skip
        panel = lay.top_view
        x0, y0, ww, hh = panel
        kx, ky = 18.0 * self.u, 3.5 * self.u  # px/m lateral, longitudinal
        surf.fill(GRASS, panel)
        lw = core.cfg.lane_width
        car_y = y0 + hh - 40 * self.u  # screen row of the car's CG
        ahead = np.linspace(-40.0 / 3.5, (hh / self.u - 40) / 3.5, 10)
        c = core.lane.preview_offset(
            np.array([s]), np.zeros(1), np.zeros(1), np.maximum(ahead, 1e-3)
        )[0]
        cx = x0 + ww / 2

        def pts(lat: np.ndarray, fwd: np.ndarray) -> list:
            return np.column_stack([cx - kx * lat, car_y - ky * fwd]).tolist()

        road = pts(c + 1.5 * lw, ahead) + pts(c - 0.5 * lw, ahead)[::-1]
        prev = surf.get_clip()
        surf.set_clip(panel)
        pygame.draw.polygon(surf, ASPHALT, road)
        for off in (-0.5 * lw, 1.5 * lw):
            pygame.draw.lines(surf, MARK, False, pts(c + off, ahead), 2)
        pygame.draw.lines(surf, DIM, False, pts(c + 0.5 * lw, ahead), 1)
        length, width = 4.2, core.cfg.car_width
        lat = np.array([-width / 2, width / 2, width / 2, -width / 2])
        fwd = np.array([-length * 0.4, -length * 0.4, length * 0.6, length * 0.6])
        cs, sn = math.cos(psi), math.sin(psi)
        body = pts(y + fwd * sn + lat * cs, fwd * cs - lat * sn)
        pygame.draw.polygon(surf, (60, 130, 220), body)
        surf.set_clip(prev)
        pygame.draw.rect(surf, PANEL, panel, 2)
        surf.fill(PANEL, lay.caption)  # a dark strip: the caption reads on sky and on grass

    def _wheel(self, surf, wheel: tuple[float, float, float], angle: float,
               target: float | None) -> None:  # fmt: skip
        cx, cy, r = wheel
        u = self.u
        spoke = max(3, round(4 * u))
        pygame.draw.circle(surf, (20, 20, 20), (cx, cy), r, max(3, int(r * 0.16)))
        for a in (angle + math.pi / 2, angle - math.pi / 2, angle + math.pi):
            pygame.draw.line(surf, (20, 20, 20), (cx, cy),
                             (cx - r * math.sin(a), cy - r * math.cos(a)), spoke)  # fmt: skip
        pygame.draw.circle(surf, (230, 180, 40),
                           (cx - r * math.sin(angle), cy - r * math.cos(angle)), 5 * u)  # fmt: skip
        if target is not None:
            pygame.draw.circle(surf, (120, 220, 255),
                               (cx - 1.25 * r * math.sin(target), cy - 1.25 * r * math.cos(target)),
                               4 * u, max(1, round(u)))  # fmt: skip

    def _chip(self, surf, rect: pygame.Rect) -> None:
        """A translucent dark backdrop, its surface cached by size (drawn every frame)."""
        img = self._chips.get(rect.size)
        if img is None:
            if len(self._chips) > 32:
                self._chips.clear()
            img = self._chips[rect.size] = pygame.Surface(rect.size)
            img.fill(PANEL)
            img.set_alpha(110)  # surface alpha: a cheaper blit than per-pixel alpha
        surf.blit(img, rect)

    def _torque_bar(self, surf, bar: pygame.Rect, torque: float, full: float) -> None:
        cx, half, top, bh = bar.centerx, bar.width / 2, bar.top, bar.height
        tick = max(3, round(4 * self.u))
        pygame.draw.rect(surf, PANEL, bar.inflate(4, 4))
        v = max(-1.0, min(1.0, torque / full))
        length = abs(v) * half
        x = cx - length if v > 0 else cx
        color = (240, 170, 40) if abs(v) < 1.0 else WARN
        pygame.draw.rect(surf, color, (x, top, length, bh))
        for frac in (-1.0, -0.5, 0.0, 0.5, 1.0):
            tx = cx - frac * half
            pygame.draw.line(surf, DIM, (tx, top - tick), (tx, top + bh + tick - 1), 1)

    def fs(self, size: float) -> int:
        """A font size given for 1024x640, at this window's scale."""
        return max(10, round(size * self.u))

    def hud_layout(self, hud: Hud) -> HudLayout:
        """Place the HUD of ``hud`` (sizes for 1024x640, scaled by :attr:`u`): label and
        progress top left, the LANE warning top centre, speed and top view top right, the
        message centred in the sky, the wheel bottom left, the torque bar bottom centre."""
        p, u, w, h = self.painter, self.u, self.w, self.h
        e = round(14 * u)  # margin to the window's edge
        gap = round(8 * u)
        wid: dict[str, pygame.Rect] = {}
        labels: list[Label] = []

        def put(name: str, label: Label) -> pygame.Rect:
            wid[name] = label.rect
            labels.append(label)
            return label.rect

        # top centre, reserved even when off so the label never runs into it
        # text over the sky sits on dark translucent chips (white on sky blue reads poorly)
        px, py = round(6 * u), round(3 * u)
        chips: list[pygame.Rect] = []
        lane = p.place("LANE", (w / 2, round(14 * u)), self.fs(36), WARN, "midtop", True)
        wid["lane"] = lane.rect.inflate(2 * px, 2 * py)
        if hud.lane_departure:
            labels.append(lane)
            chips.append(wid["lane"])
        speed = p.place(f"{hud.speed_kmh:.0f} km/h", (w - e, round(10 * u)), self.fs(40), TEXT,
                        "topright", True)  # fmt: skip
        labels.append(speed)
        wid["speed"] = speed.rect.inflate(2 * px, 2 * py)
        chips.append(wid["speed"])
        # top left: label and progress on one chip, as wide as the widest line of the run
        room = wid["lane"].left - gap - e - px
        status: list[Label] = []
        if hud.label:
            size = self.fs(34)
            status.append(p.place(p.fit(hud.label, size, room, True), (e, round(10 * u)), size,
                                  TEXT, "topleft", True))  # fmt: skip

        def progress(t: float) -> str:
            return "  ".join(q for q in (hud.progress, f"{t:5.1f} / {hud.duration:.0f} s") if q)

        size = self.fs(22)
        status.append(p.place(p.fit(progress(hud.time), size, room), (e, round(44 * u)), size))
        last = p.size(progress(max(hud.duration, hud.time)), size)[0]  # the run's widest
        widest = max([last] + [q.rect.width for q in status])
        top, bottom = status[0].rect.top, status[-1].rect.bottom
        wid["status"] = pygame.Rect(e - px, top - py, min(widest, room) + 2 * px,
                                    bottom - top + 2 * py)  # fmt: skip
        chips.append(wid["status"])
        labels.extend(status)
        # top right: the top view under the speed, its caption on a strip below it
        top_view = caption = None
        right = w - e  # the message stays left of the top view
        if self.top_view:
            ww, hh = round(180 * u), round(250 * u)
            below = max(wid["speed"].bottom, wid["lane"].bottom) + gap
            top_view = pygame.Rect(w - e - ww, below, ww, hh)
            size = self.fs(16)
            cap = p.place("top view", (top_view.left + round(5 * u), top_view.bottom + 1), size,
                          DIM)  # fmt: skip
            caption = pygame.Rect(top_view.left, top_view.bottom, ww, cap.rect.height + 2)
            labels.append(cap)
            wid["top_view"] = top_view.union(caption)
            right = top_view.left - gap
        # bottom left: the wheel (the joystick's ghost mark rides at 1.25 r) and its angle
        r = 42 * u
        reach = 1.25 * r + 5 * u  # the ghost mark's outer edge
        cx = e + reach
        angle = p.place(f"{math.degrees(hud.wheel_angle):+6.1f} deg", (cx, h - round(6 * u)),
                        self.fs(18), TEXT, "midbottom")  # fmt: skip
        labels.append(angle)
        cy = angle.rect.top - round(2 * u) - reach
        ring = pygame.Rect(round(cx - reach), round(cy - reach), round(2 * reach) + 1,
                           round(2 * reach) + 1)  # fmt: skip
        wid["wheel"] = ring.union(angle.rect)
        # bottom centre: the torque bar, its read-out above it
        half, bh, tick = round(184 * u), max(8, round(16 * u)), max(3, round(4 * u))
        bar = pygame.Rect(0, 0, 2 * half, bh)
        bar.midbottom = (w // 2, h - round(18 * u))
        torque = hud.torque if abs(hud.torque) >= 0.05 else 0.0  # no "-0.0"
        read = p.place(f"steering torque {torque:+5.1f} N m", (w / 2, bar.top - tick - 2),
                       self.fs(20), TEXT, "midbottom")  # fmt: skip
        labels.append(read)
        wid["torque"] = bar.inflate(4, 2 * tick + 4).union(read.rect)
        # the message: centred on the window, between the left column and the top view
        panel = None
        if hud.message:
            size, pad = self.fs(30), round(12 * u)
            half_w = min(w / 2 - e, right - w / 2)
            lines = [q for part in hud.message.split("\n")
                     for q in p.wrap(part, size, int(2 * half_w - 2 * pad), True)]  # fmt: skip
            lh = p.line_height(size, True)
            top = round(0.3 * h - len(lines) * lh / 2)
            placed = [p.place(q, (w / 2, top + i * lh), size, TEXT, "midtop", True)
                      for i, q in enumerate(lines)]  # fmt: skip
            panel = placed[0].rect.unionall([q.rect for q in placed]).inflate(2 * pad, 2 * pad)
            labels.extend(placed)
            wid["message"] = panel
        return HudLayout(wid, labels, chips, top_view, caption, (cx, cy, r), bar, panel)

    def _hud(self, surf, hud: Hud, lay: HudLayout) -> None:
        if hud.lane_departure:
            pygame.draw.rect(surf, WARN, (0, 0, self.w, self.h), max(4, round(6 * self.u)))
        self._wheel(surf, lay.wheel, hud.wheel_angle, hud.target_angle)
        self._torque_bar(surf, lay.bar, hud.torque, hud.torque_full_scale)
        for chip in lay.chips:
            self._chip(surf, chip)
        if lay.message is not None:
            draw_panel(surf, lay.message, 190)
        for label in lay.labels:
            self.painter.draw(surf, label)


def draw_panel(surf, rect, alpha: int = 210) -> None:
    """A translucent dark panel (menus, rating form)."""
    panel = pygame.Surface((rect[2], rect[3]), pygame.SRCALPHA)
    panel.fill((*PANEL, alpha))
    surf.blit(panel, (rect[0], rect[1]))
