"""The README's screenshot of the HTML report: its first screen in headless chromium.

    practice import evidence/paper evidence/atari100k --results-dir results-all
    practice report --html docs/report.html --results-dir results-all
    python benchmarks/report_screenshot.py docs/report.html docs/report.png

Prints where the verdict table sits on the first screen (it must be on it).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from practicecli.look import browser
from practicecli.results import files


def main(page: str, png: str, width: int = 1280, height: int = 900) -> None:
    shot = browser.screenshot(Path(page), width, height, element="verdicts")
    files.write_bytes(Path(png), shot.png)
    box = shot.layout["element"]
    facts = {
        "page": page,
        "screenshot": png,
        "viewport": shot.layout["viewport"],
        "verdict_table": box,
        "on_first_screen": bool(box and box["top"] >= 0 and box["bottom"] <= height),
        "images": shot.layout["images"],
        "resources_fetched": shot.layout["resources"],
    }
    print(json.dumps(facts, indent=1))
    if not facts["on_first_screen"]:
        sys.exit(1)


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit("usage: python benchmarks/report_screenshot.py PAGE.html SHOT.png")
    main(sys.argv[1], sys.argv[2])
