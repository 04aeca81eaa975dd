"""The fleet report opened from disk in headless Chromium: what a person sees, offline."""

from __future__ import annotations

import shutil
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest

from zsd_replay.report.fleet import INDEX_NAME
from zsd_replay.report.html import STATE_COLOURS

CHROMIUM = Path("/usr/bin/chromium")
# No GPU and a closed network: the report must need neither.
ARGS = [
    "--no-sandbox",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    if not CHROMIUM.exists() or shutil.which(str(CHROMIUM)) is None:
        pytest.skip(f"chromium not installed at {CHROMIUM} (apt-get install -y chromium)")
    sync_api = pytest.importorskip("playwright.sync_api", reason="playwright not installed")
    with sync_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=str(CHROMIUM), args=ARGS)
        yield b
        b.close()


def _open(browser: Any, path: Path) -> tuple[Any, list[str]]:
    page = browser.new_page(viewport={"width": 1400, "height": 900})
    requested: list[str] = []
    page.on("request", lambda r: requested.append(r.url))
    page.goto(path.as_uri())
    return page, requested


def _shot(locator: Any, out: Path) -> np.ndarray:
    """A screenshot of what ``locator`` shows (scrolled into view), as RGB."""
    locator.screenshot(path=str(out))
    image = cv2.imread(str(out))
    assert image is not None
    return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)


def _has_colour(image: np.ndarray, hex_colour: str, tol: int = 30) -> int:
    rgb = np.array([int(hex_colour[i : i + 2], 16) for i in (1, 3, 5)], np.int16)
    return int((np.abs(image.astype(np.int16) - rgb).max(axis=2) <= tol).sum())


def test_the_table_sorts_and_the_strips_and_plots_are_drawn(
    browser: Any, fleet: dict[str, Path], tmp_path: Path
) -> None:
    page, requested = _open(browser, fleet["report"] / INDEX_NAME)
    names = lambda: page.eval_on_selector_all(  # noqa: E731
        "#fleet tbody tr", "rows => rows.map(r => r.dataset.name)"
    )
    assert names()[0] == "torn"  # damaged first
    page.click("#fleet thead th:nth-child(1)")
    assert names() == ["idle", "slow", "torn"]
    page.click("#fleet thead th:nth-child(1)")
    assert names() == ["torn", "slow", "idle"]
    full = tmp_path / "index.png"
    page.screenshot(path=str(full), full_page=True)
    assert full.stat().st_size > 10_000
    strip = _shot(page.locator("#fleet tr[data-name='idle'] svg.strip"), tmp_path / "s.png")
    assert _has_colour(strip, STATE_COLOURS["vibration"]) > 0.5 * strip.shape[0] * strip.shape[1]
    shares = _shot(page.locator("#plot-shares svg").first, tmp_path / "shares.png")
    assert _has_colour(shares, STATE_COLOURS["moving"]) > 100
    assert _has_colour(shares, STATE_COLOURS["vibration"]) > 100
    hist = _shot(page.locator("#plot-mean_displacement_px svg"), tmp_path / "h.png")
    assert hist.std() > 10
    assert all(u.startswith(("file:", "data:")) for u in requested), requested
    page.close()


def test_each_event_shows_its_frame(browser: Any, fleet: dict[str, Path], tmp_path: Path) -> None:
    page, requested = _open(browser, fleet["report"] / "rec" / "idle.html")
    widths = page.eval_on_selector_all("img.thumb", "imgs => imgs.map(i => i.naturalWidth)")
    assert widths and all(w == 128 for w in widths)
    thumb = _shot(page.locator("img.thumb").first, tmp_path / "thumb.png")
    assert thumb.std() > 10  # a picture, not a blank box
    assert page.locator("tr.event").count() == len(widths)
    starts = lambda: page.eval_on_selector_all(  # noqa: E731
        "#events > tbody > tr", "rows => rows.map(r => Number(r.dataset.startNs))"
    )
    page.click("#events thead th:nth-child(4)")  # seconds into: ascending, then descending
    assert starts() == sorted(starts())
    page.click("#events thead th:nth-child(4)")
    assert starts() == sorted(starts(), reverse=True)
    assert all(u.startswith(("file:", "data:")) for u in requested), requested
    page.close()
