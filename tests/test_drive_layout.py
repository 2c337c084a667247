"""Layout of the ``aerohandling drive`` window: the rating form and the driving view's HUD fit
every window from the minimum (800x500) up, with nothing overlapping or clipped. Headless
(SDL's dummy video driver); the rectangles are the ones the drawing uses, measured with the
fonts drawn."""

from __future__ import annotations

import os
from itertools import combinations

os.environ["SDL_VIDEODRIVER"] = "dummy"
os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

import pygame  # noqa: E402
import pytest  # noqa: E402

from aerohandling.envs.viewer import MIN_SIZE, DriverView, Hud  # noqa: E402
from aerohandling.evaluation.hil.app import READY_MESSAGE, DriveOptions  # noqa: E402
from aerohandling.evaluation.hil.ratings import PROMPTS, RatingForm  # noqa: E402

SIZES = [(800, 500), (1024, 640), (1280, 800), (1920, 1080), (2560, 1080), (800, 1000)]
FOUR = list(PROMPTS)


@pytest.fixture(scope="module", autouse=True)
def fonts():
    pygame.display.init()
    pygame.font.init()
    yield
    pygame.display.quit()


def overlaps(widgets: dict[str, pygame.Rect]) -> list[tuple[str, str]]:
    return [(a, b) for (a, ra), (b, rb) in combinations(widgets.items(), 2) if ra.colliderect(rb)]


def outside(widgets: dict[str, pygame.Rect], frame: pygame.Rect) -> list[str]:
    return [n for n, r in widgets.items() if not frame.contains(r)]


@pytest.mark.parametrize("size", SIZES, ids=lambda s: f"{s[0]}x{s[1]}")
def test_rating_form_fits_without_overlap(size):
    title = "Rate Car 417  (run 12 of 16)"
    form = RatingForm(FOUR, size, title)
    lay = form.lay
    window = pygame.Rect(0, 0, *size)
    assert window.contains(lay.panel)
    assert overlaps(lay.widgets) == []
    assert outside(lay.widgets, lay.panel) == []
    # every string drawn lies in the panel, and none was shortened at these sizes
    assert outside({n: lab.rect for n, lab in lay.labels.items()}, lay.panel) == []
    assert not any(lab.text.endswith("...") for lab in lay.labels.values())
    assert lay.labels["title"].text == title
    # the labels of the boxes and of Submit lie inside them
    for name, lab in lay.labels.items():
        if name.startswith("box:") or name == "submit":
            assert lay.widgets[name].contains(lab.rect), name
    # the help names Escape truthfully: the run stays stored, without ratings
    shown = " ".join(lab.text for n, lab in lay.labels.items() if n.startswith("help:"))
    assert "Esc" in shown and "stays stored, without ratings" in shown
    # a row's frame (drawn around the selected one) holds its widgets and no other's
    for i, frame in enumerate(lay.rows):
        assert window.contains(frame)
        for name, r in lay.widgets.items():
            kind, _, rest = name.partition(":")
            mine = kind in ("name", "hint", "box") and rest.split(":")[0] == str(i)
            assert frame.contains(r) if mine else not frame.colliderect(r), (i, name)
    # the click targets are the boxes drawn: a click on a box's centre rates that box
    ev = pygame.event.Event(pygame.MOUSEBUTTONDOWN, button=1, pos=form.box_rect(3, 10).center)
    form.handle(ev)
    assert form.values[FOUR[3]] == 10


def test_rating_form_draws_what_it_laid_out():
    form = RatingForm(FOUR, (1024, 640))
    surf = pygame.Surface((1024, 640))
    form.draw(surf)
    box = form.box_rect(0, 4)
    assert surf.get_at(box.topleft)[:3] == (70, 74, 82)  # an unchosen box
    form.handle(pygame.event.Event(pygame.KEYDOWN, key=pygame.K_4))
    form.draw(surf)
    assert surf.get_at(box.topleft)[:3] == (240, 170, 40)  # chosen


def test_rating_form_too_many_rows_for_the_window_is_an_error():
    with pytest.raises(ValueError, match=r"800x500 window has room for \d+ rated attributes"):
        RatingForm(FOUR * 3, (800, 500))


@pytest.mark.parametrize("top_view", [True, False])
@pytest.mark.parametrize("size", SIZES, ids=lambda s: f"{s[0]}x{s[1]}")
def test_hud_fits_without_overlap(size, top_view):
    view = DriverView(size, top_view=top_view)
    # the widest read-outs there are, the warning on and the ready message shown
    hud = Hud(label="Car 417", progress="run 12 of 16", time=3599.9, duration=3600,
              speed_kmh=250.0, torque=-99.9, wheel_angle=-12.3, target_angle=2.0,
              lane_departure=True, message=READY_MESSAGE)  # fmt: skip
    lay = view.hud_layout(hud)
    window = pygame.Rect(0, 0, *size)
    assert set(lay.widgets) == {"status", "speed", "lane", "wheel", "torque", "message"} | (
        {"top_view"} if top_view else set())  # fmt: skip
    assert all(window.contains(c) and c in lay.widgets.values() for c in lay.chips)
    assert overlaps(lay.widgets) == []
    assert outside(lay.widgets, window) == []
    # every string lies inside one widget, none shortened
    for lab in lay.labels:
        assert any(r.contains(lab.rect) for r in lay.widgets.values()), lab.text
        assert not lab.text.endswith("...")
    # the joystick's ghost mark, wherever the target is, stays in the wheel's widget
    cx, cy, r = lay.wheel
    reach = 1.25 * r + 4 * view.u  # the mark's radius is 4 px at 1024x640
    mark = pygame.Rect(0, 0, round(2 * reach), round(2 * reach))
    mark.center = (round(cx), round(cy))
    assert lay.widgets["wheel"].contains(mark)


def test_hud_shortens_a_long_label_instead_of_running_into_the_warning():
    view = DriverView((800, 500))
    long = "configurations/a_very_long_configuration_file_name_of_a_free_drive.yaml"
    lay = view.hud_layout(Hud(label=long, lane_departure=True))
    label = lay.labels[[lab.size for lab in lay.labels].index(view.fs(34))]
    assert label.text.endswith("...") and long.startswith(label.text[:-3])
    assert lay.widgets["status"].contains(label.rect)
    assert not lay.widgets["status"].colliderect(lay.widgets["lane"])


def test_window_smaller_than_the_minimum_is_refused():
    w, h = MIN_SIZE
    for bad in ((w - 1, h), (w, h - 1)):
        with pytest.raises(ValueError, match=f"at least {w}x{h}"):
            DriveOptions(size=bad)
        with pytest.raises(ValueError, match=f"at least {w}x{h}"):
            RatingForm(FOUR, bad)
