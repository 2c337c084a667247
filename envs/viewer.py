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


class TextPainter:
    """Cached text rendering with a log of every string shown."""

    def __init__(self, cache_size: int = 512) -> None:
        if not pygame.font.get_init():
            pygame.font.init()
        self._fonts: dict[tuple[int, bool], Any] = {}
        self._cache: OrderedDict = OrderedDict()
        self._cache_size = cache_size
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

    def text(
        self,
        surf,
        text: str,
        pos: tuple[float, float],
        size: int = 22,
        color=TEXT,
        anchor: str = "topleft",
        bold: bool = False,
    ):
        """Draw ``text`` with its ``anchor`` (a pygame.Rect attribute) at ``pos``; its rect."""
        img = self.render(text, size, color, bold)
        rect = img.get_rect(**{anchor: (int(round(pos[0])), int(round(pos[1])))})
        surf.blit(img, rect)
        return rect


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
    message: str = ""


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
        self.w, self.h = int(size[0]), int(size[1])
        self.f = 0.5 * self.w / math.tan(math.radians(fov_deg) / 2)
        self.eye_height = float(eye_height)
        self.eye_lateral = float(eye_lateral)
        self.top_view = top_view
        self.horizon = 0.42 * self.h
        self.painter = painter or TextPainter()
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
        self._scene(surf, core, s, float(x[pl.Y]), float(x[pl.PSI]))
        self._bonnet(surf)
        if self.top_view:
            self._top(surf, core, s, float(x[pl.Y]), float(x[pl.PSI]))
        self._hud(surf, hud)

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

    def _top(self, surf, core: LaneKeepCore, s: float, y: float, psi: float) -> None:
        x0, y0, ww, hh = self.w - 190, 64, 180, 250
        kx, ky = 18.0, 3.5  # px/m lateral, longitudinal
        panel = pygame.Rect(x0, y0, ww, hh)
        surf.fill(GRASS, panel)
        lw = core.cfg.lane_width
        car_y = y0 + hh - 40  # screen row of the car's CG
        ahead = np.linspace(-40.0 / ky, (hh - 40) / ky, 10)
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
        self.painter.text(surf, "top view", (x0 + 4, y0 + hh + 2), 16, DIM)

    def _wheel(self, surf, center: tuple[float, float], r: float, angle: float,
               target: float | None) -> None:  # fmt: skip
        cx, cy = center
        pygame.draw.circle(surf, (20, 20, 20), (cx, cy), r, max(3, int(r * 0.16)))
        for a in (angle + math.pi / 2, angle - math.pi / 2, angle + math.pi):
            pygame.draw.line(surf, (20, 20, 20), (cx, cy),
                             (cx - r * math.sin(a), cy - r * math.cos(a)), 4)  # fmt: skip
        pygame.draw.circle(surf, (230, 180, 40),
                           (cx - r * math.sin(angle), cy - r * math.cos(angle)), 5)  # fmt: skip
        if target is not None:
            pygame.draw.circle(surf, (120, 220, 255),
                               (cx - 1.25 * r * math.sin(target), cy - 1.25 * r * math.cos(target)),
                               4, 1)  # fmt: skip

    def _torque_bar(self, surf, torque: float, full: float) -> None:
        w, h = self.w, self.h
        half = 0.18 * w
        cx, top, bh = w / 2, h - 34, 16
        pygame.draw.rect(surf, PANEL, (cx - half - 2, top - 2, 2 * half + 4, bh + 4))
        v = max(-1.0, min(1.0, torque / full))
        length = abs(v) * half
        x = cx - length if v > 0 else cx
        color = (240, 170, 40) if abs(v) < 1.0 else WARN
        pygame.draw.rect(surf, color, (x, top, length, bh))
        for frac in (-1.0, -0.5, 0.0, 0.5, 1.0):
            tx = cx - frac * half
            pygame.draw.line(surf, DIM, (tx, top - 4), (tx, top + bh + 3), 1)
        self.painter.text(
            surf, f"steering torque {torque:+5.1f} N m", (cx, top - 6), 20, TEXT, "midbottom"
        )

    def _hud(self, surf, hud: Hud) -> None:
        p = self.painter
        w, h = self.w, self.h
        if hud.label:
            p.text(surf, hud.label, (14, 10), 34, TEXT, bold=True)
        line = "  ".join(t for t in (hud.progress, f"{hud.time:5.1f} / {hud.duration:.0f} s") if t)
        p.text(surf, line, (14, 44), 22, TEXT)
        p.text(surf, f"{hud.speed_kmh:.0f} km/h", (w - 14, 10), 40, TEXT, "topright", True)
        self._wheel(surf, (0.09 * w, h - 0.11 * h), 0.065 * h, hud.wheel_angle, hud.target_angle)
        p.text(surf, f"{math.degrees(hud.wheel_angle):+6.1f} deg",
               (0.09 * w, h - 0.02 * h), 18, TEXT, "midbottom")  # fmt: skip
        self._torque_bar(surf, hud.torque, hud.torque_full_scale)
        if hud.lane_departure:
            pygame.draw.rect(surf, WARN, (0, 0, w, h), 6)
            p.text(surf, "LANE", (w / 2, 14), 36, WARN, "midtop", True)
        if hud.message:
            p.text(surf, hud.message, (w / 2, 0.3 * h), 30, TEXT, "center", True)


def draw_panel(surf, rect, alpha: int = 210) -> None:
    """A translucent dark panel (menus, rating form)."""
    panel = pygame.Surface((rect[2], rect[3]), pygame.SRCALPHA)
    panel.fill((*PANEL, alpha))
    surf.blit(panel, (rect[0], rect[1]))
