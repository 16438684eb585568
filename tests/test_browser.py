"""A headless browser's view of the report page (Debian's chromium through chromedriver;
.ci/run installs them): the verdicts on the first screen."""

from __future__ import annotations

import io

import numpy as np
import pytest
from matplotlib import image as mpimg
from test_html_report import claim1_store  # noqa: F401 (a fixture)

from practicecli.look import browser, html_report
from practicecli.results import files
from practicecli.thesis import report


@pytest.mark.slow
def test_the_page_renders_in_a_headless_browser_with_the_verdicts_on_the_first_screen(
    claim1_store,  # noqa: F811 (the fixture imported above)
    tmp_path,
):
    page = tmp_path / "report.html"
    files.write_text(page, html_report.render(claim1_store, reading=report.readings.get("careful")))
    shot = browser.screenshot(page, 1280, 900, element="verdicts")
    layout = shot.layout
    assert layout["viewport"] == {"width": 1280, "height": 900}
    box = layout["element"]
    assert box is not None and box["top"] >= 0 and box["bottom"] <= 900  # first screen
    assert layout["page_height"] > 900  # the claims follow below
    assert layout["resources"] == []  # nothing fetched
    assert layout["images"] >= 1 and layout["images_broken"] == 0
    assert layout["images_without_alt"] == 0
    assert layout["headings"][:2] == ["H1", "H2"] and layout["headings"].count("H1") == 1
    pixels = mpimg.imread(io.BytesIO(shot.png), format="png")[..., :3]
    assert pixels.shape[:2] == (900, 1280)
    ink = (pixels.min(axis=2) < 0.9).mean()  # share of pixels darker than near-white
    assert 0.02 < ink < 0.6, ink  # text and tables, not a blank or a black screen
    # the green "supported" badge of claim 1 is drawn (#dafbe1 background)
    green = np.all(np.abs(pixels - np.array([0xDA, 0xFB, 0xE1]) / 255) < 0.02, axis=2)
    assert green.sum() > 200
