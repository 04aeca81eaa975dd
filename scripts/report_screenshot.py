"""Make the README's screenshot of the fleet report: the sample recordings and a torn one.

Usage: python scripts/report_screenshot.py [-o scripts/fleet_report.png]

Runs ``zsd-replay batch recordings/ --report`` (with a copy of ``stop_and_go`` cut in half,
to show a damaged row) in a temporary folder, opens the report in headless Chromium
(``/usr/bin/chromium`` through playwright, no network) and saves the top of the page.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import cv2

ROOT = Path(__file__).resolve().parents[1]
ARGS = ["--no-sandbox", "--disable-background-networking", "--disable-sync", "--no-first-run"]


def main() -> None:
    """Batch, report, screenshot."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-o", "--output", type=Path, default=ROOT / "scripts" / "fleet_report.png")
    args = parser.parse_args()
    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory(prefix="zsd-shot-") as tmp:
        recs = Path(tmp) / "day"
        recs.mkdir()
        for path in sorted((ROOT / "recordings").glob("*.mcap")):
            shutil.copy(path, recs / path.name)
        whole = (recs / "stop_and_go.mcap").read_bytes()
        (recs / "stop_and_go_torn.mcap").write_bytes(whole[: len(whole) // 2])
        out, report = Path(tmp) / "out", Path(tmp) / "report"
        zsd = Path(sys.executable).with_name("zsd-replay")
        run = [str(zsd), "batch", str(recs), "-o", str(out), "--workers", "2"]
        subprocess.run([*run, "--report", str(report)], check=False, capture_output=True)
        png = Path(tmp) / "full.png"
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path="/usr/bin/chromium", args=ARGS)
            page = browser.new_page(viewport={"width": 1400, "height": 900})
            page.goto((report / "index.html").as_uri())
            page.screenshot(path=str(png), full_page=True)
            browser.close()
        image = cv2.imread(str(png))
        used = (image < 250).any(axis=(1, 2)).nonzero()[0]  # leave out the blank page below
        image = image[: int(used.max()) + 12] if used.size else image
        size = (900, image.shape[0] * 900 // image.shape[1])  # under 150 KB
        image = cv2.resize(image, size, interpolation=cv2.INTER_AREA)
        cv2.imwrite(str(args.output), image, [cv2.IMWRITE_PNG_COMPRESSION, 9])
    print(f"{args.output}: {args.output.stat().st_size / 1000:.0f} KB")


if __name__ == "__main__":
    main()
