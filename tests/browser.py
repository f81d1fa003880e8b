"""Open HTML reports in headless Chromium (via Selenium) and check what a reader would see:
every image loaded, no broken local link, a page that is not blank.

Chromium and its driver are system packages (``make browser`` installs them on Debian or
Ubuntu); :func:`browser` skips the calling test, saying why, where either is missing.
"""

from __future__ import annotations

import io
import os
import shutil
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import unquote, urlsplit

import pytest

BROWSERS = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
WIDTH, HEIGHT = 1280, 2400  # a laptop's width; tall enough to hold a page's first tables

_IMAGES_JS = """return Array.from(document.images).map(
    i => [i.getAttribute('src'), i.complete ? i.naturalWidth : 0]);"""
_LINKS_JS = (
    "return Array.from(document.querySelectorAll('a[href]')).map(a => a.getAttribute('href'));"
)
_OVERFLOW_JS = """return Array.from(document.querySelectorAll('table, img')).filter(e => {
    const r = e.getBoundingClientRect();
    if (r.right <= window.innerWidth + 1) return false;
    // a table that scrolls inside its own box (overflow-x: auto) is fine
    for (let p = e; p; p = p.parentElement) {
        const o = getComputedStyle(p).overflowX;
        if ((o === 'auto' || o === 'scroll') && p.clientWidth <= window.innerWidth) return false;
    }
    return true;
}).map(e => e.tagName + ' ' + (e.getAttribute('src') || e.className || ''));"""


@dataclass
class PageCheck:
    """What one page showed: the images that did not load, the local links that lead
    nowhere, the elements wider than the window with no scroll box, and a screenshot."""

    path: Path
    images: int = 0
    broken_images: list[str] = field(default_factory=list)
    broken_links: list[str] = field(default_factory=list)
    overflowing: list[str] = field(default_factory=list)
    colours: int = 0
    screenshot: bytes = b""
    blank_margins: list[str] = field(default_factory=list)
    """Images whose left or right blank margin is over :data:`MAX_BLANK` of their width."""

    @property
    def problems(self) -> list[str]:
        out = [f"image not loaded: {s}" for s in self.broken_images]
        out += [f"broken link: {s}" for s in self.broken_links]
        out += [f"wider than the window: {s}" for s in self.overflowing]
        out += [f"blank margin: {s}" for s in self.blank_margins]
        if self.colours <= 1:
            out.append("blank page (one colour)")
        return [f"{self.path.name}: {p}" for p in out]


#: The most of an image's width that may be blank on its left or right (a figure whose axes
#: sit in one half of the image, pushed there by a wide footer, leaves 40-55%).
MAX_BLANK = 0.2


def blank_margins(png: bytes) -> tuple[float, float]:
    """The fractions of an image's width, on the left and on the right, that are one flat
    colour (the background) from top to bottom."""
    import numpy as np
    from PIL import Image

    with Image.open(io.BytesIO(png)) as im:
        a = np.asarray(im.convert("RGB"), dtype=np.int16)
    flat = (np.abs(a - a[0, 0]).max(axis=2) <= 8).all(axis=0)  # columns all background
    if flat.all():  # one flat colour: nothing in it to be pushed aside
        return 0.0, 0.0
    return int(np.argmin(flat)) / flat.size, int(np.argmin(flat[::-1])) / flat.size


def _image_bytes(src: str, page: Path) -> bytes | None:
    if src.startswith("data:image/png;base64,"):
        import base64

        try:
            return base64.b64decode(src.split(",", 1)[1])
        except ValueError:
            return None
    target = _local_target(src, page)
    if target is not None and target.suffix == ".png" and target.is_file():
        return target.read_bytes()
    return None


def find_browser() -> tuple[str, str] | None:
    """(browser, driver) executables on PATH, or None."""
    exe = next((p for b in BROWSERS if (p := shutil.which(b))), None)
    driver = shutil.which("chromedriver")
    return (exe, driver) if exe and driver else None


@contextmanager
def browser() -> Iterator[object]:
    """A headless Chromium driven by Selenium; skips the test where none can run."""
    webdriver = pytest.importorskip("selenium.webdriver", reason="selenium is not installed")
    found = find_browser()
    if found is None:
        pytest.skip("no Chromium and chromedriver on PATH (`make browser` installs them)")
    exe, driver_path = found
    opts = webdriver.ChromeOptions()
    opts.binary_location = exe
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                f"--window-size={WIDTH},{HEIGHT}", "--allow-file-access-from-files"):  # fmt: skip
        opts.add_argument(arg)
    # an explicit driver path: Selenium Manager would otherwise try to download one
    service = webdriver.ChromeService(executable_path=driver_path)
    try:
        drv = webdriver.Chrome(options=opts, service=service)
    except Exception as e:  # a browser that cannot start here (no shared libraries, etc.)
        pytest.skip(f"Chromium did not start: {str(e).splitlines()[0]}")
    try:
        yield drv
    finally:
        drv.quit()


def _local_target(href: str, page: Path) -> Path | None:
    """The file a local link points to, or None for web links and in-page anchors."""
    parts = urlsplit(href)
    if parts.scheme in ("http", "https", "mailto", "data", "javascript") or not parts.path:
        return None
    if parts.scheme == "file":
        return Path(unquote(parts.path))
    return (page.parent / unquote(parts.path)).resolve()


def check_page(drv, path: Path) -> PageCheck:
    """Load ``path`` and look at it as a reader would."""
    from PIL import Image

    path = Path(path).resolve()
    drv.get(path.as_uri())
    drv.execute_async_script(  # wait until every image has loaded or failed
        "const done = arguments[arguments.length - 1];"
        "Promise.all(Array.from(document.images).map(i => i.complete ? 0 :"
        " new Promise(r => { i.onload = i.onerror = r; }))).then(() => done());"
    )
    check = PageCheck(path)
    images = drv.execute_script(_IMAGES_JS)
    check.images = len(images)
    check.broken_images = [src for src, w in images if not w]
    for src, w in images:
        data = _image_bytes(src, path) if w else None
        if data is None:
            continue
        try:
            left, right = blank_margins(data)
        except OSError:  # not an image PIL reads; the browser's check covers it
            continue
        if max(left, right) > MAX_BLANK:
            name = src if not src.startswith("data:") else "an inline image"
            check.blank_margins.append(f"{name} ({left:.0%} left, {right:.0%} right)")
    for href in drv.execute_script(_LINKS_JS):
        target = _local_target(href, path)
        if target is not None and not target.exists():
            check.broken_links.append(href)
    check.overflowing = drv.execute_script(_OVERFLOW_JS)
    check.screenshot = drv.get_screenshot_as_png()
    with Image.open(io.BytesIO(check.screenshot)) as im:
        colours = im.convert("RGB").getcolors(maxcolors=256)
    check.colours = 257 if colours is None else len(colours)  # None: more than 256
    return check


def save_screenshots(checks: list[PageCheck]) -> None:
    """Write each page's screenshot to ``$RGSC_SCREENSHOTS/<page>.png`` when that is set,
    so that a person can look at what the test saw."""
    folder = os.environ.get("RGSC_SCREENSHOTS")
    if not folder:
        return
    Path(folder).mkdir(parents=True, exist_ok=True)
    for c in checks:
        (Path(folder) / f"{c.path.stem}.png").write_bytes(c.screenshot)
