"""Open a page in a real headless browser (Debian's chromium through chromedriver and
Selenium): a screenshot of the first screen and where things are on it.

Used by the HTML report's test and by ``benchmarks/report_screenshot.py`` (the README's
screenshot). Chromium is started with every background service off and a resolver that
maps every host name to nothing, so opening a page makes no network traffic; the only
connection is chromedriver's, on loopback.
"""

from __future__ import annotations

import os
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from practicecli.errors import RunFailure

BROWSERS = ("chromium", "chromium-browser", "google-chrome")
DRIVERS = ("chromedriver",)
FLAGS = (
    "--headless=new",
    "--no-sandbox",  # root in a container
    "--disable-gpu",
    "--disable-dev-shm-usage",
    "--hide-scrollbars",
    "--force-device-scale-factor=1",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-default-apps",
    "--disable-domain-reliability",
    "--disable-sync",
    "--metrics-recording-only",
    "--no-pings",
    "--host-resolver-rules=MAP * ~NOTFOUND",
)

# Wait until the page's fonts are loaded and two frames are drawn: measured before that, a
# loaded machine can report the fallback font's wrapping (a taller table).
SETTLED_JS = """
const done = arguments[arguments.length - 1];
document.fonts.ready.then(() => requestAnimationFrame(() => requestAnimationFrame(
  () => done(true))));
"""

LAYOUT_JS = """
const box = (el) => { if (!el) return null; const r = el.getBoundingClientRect();
  return {top: r.top, bottom: r.bottom, left: r.left, right: r.right}; };
const want = arguments[0];
const images = Array.from(document.images);
return {
  viewport: {width: window.innerWidth, height: window.innerHeight},
  page_height: document.documentElement.scrollHeight,
  element: box(want ? document.getElementById(want) : null),
  resources: performance.getEntriesByType('resource').map(e => e.name),
  images: images.length,
  images_broken: images.filter(i => !(i.complete && i.naturalWidth > 0)).length,
  images_without_alt: images.filter(i => !i.getAttribute('alt')).length,
  headings: Array.from(document.querySelectorAll('h1,h2,h3')).map(h => h.tagName),
  title: document.title,
};
"""


@dataclass
class Shot:
    png: bytes  # the first screen
    layout: dict[str, Any]  # LAYOUT_JS's answer


def find(names: tuple[str, ...], what: str, package: str) -> str:
    for name in names:
        path = shutil.which(name)
        if path:
            return path
    raise RunFailure(
        f"{what} not found (looked for {', '.join(names)} on PATH); on Debian: "
        f"apt-get install {package}"
    )


def screenshot(page: Path, width: int = 1280, height: int = 900, element: str = "") -> Shot:
    """Open ``page`` (a file) at a ``width`` x ``height`` viewport; the first screen as
    PNG and the layout facts, with the box of the element whose id is ``element``."""
    os.environ.setdefault("SE_AVOID_STATS", "true")  # Selenium Manager: no usage stats
    try:
        from selenium import webdriver
        from selenium.webdriver.chrome.service import Service
    except ImportError:
        raise RunFailure(
            "the browser check needs Selenium (pip install 'practicecli[test]')"
        ) from None
    binary = find(BROWSERS, "a chromium browser", "chromium")
    driver_path = find(DRIVERS, "chromedriver", "chromium-driver")
    options = webdriver.ChromeOptions()
    options.binary_location = binary
    for flag in (*FLAGS, f"--window-size={width},{height}"):
        options.add_argument(flag)
    driver = webdriver.Chrome(service=Service(executable_path=driver_path), options=options)
    try:
        driver.execute_cdp_cmd(
            "Emulation.setDeviceMetricsOverride",
            {"width": width, "height": height, "deviceScaleFactor": 1, "mobile": False},
        )
        driver.set_script_timeout(60)
        driver.get(page.resolve().as_uri())
        driver.execute_async_script(SETTLED_JS)
        layout = driver.execute_script(LAYOUT_JS, element)
        png = driver.get_screenshot_as_png()
    finally:
        driver.quit()
    return Shot(png, layout)
