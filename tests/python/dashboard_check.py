"""Drives U0's dashboard in headless Chromium (Debian's package, through Playwright) and says what it saw.

    dashboard_check.py URL TOKEN MISSION JOB OUT_DIR

Loads each page with the viewer token, fails on any console error or uncaught exception, and
checks, between two of the page's own polls (<body data-polls>): every UAV is on the map and one
has moved; the sphere view draws its m x n grid and shows a clicked cell's picture; the training
job's reward curve gains points.
Saves a screenshot of each page in OUT_DIR and prints one JSON line of what it measured.
"""

import json
import os
import sys
import time
from pathlib import Path

from playwright.sync_api import sync_playwright

CHROMIUM = os.environ.get("CHROMIUM", "/usr/bin/chromium")
if not os.path.exists(CHROMIUM):
    sys.exit(f"no Chromium at {CHROMIUM}: tests/setup.sh installs Debian's chromium package (or set CHROMIUM)")


def main(url, token, mission, job, out):
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    errors = []
    seen = {}
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=["--no-sandbox"])
        page = browser.new_page(viewport={"width": 1500, "height": 1000})
        page.on("console", lambda m: errors.append(f"console {m.type}: {m.text}") if m.type == "error" else None)
        page.on("pageerror", lambda e: errors.append(f"uncaught: {e}"))

        def polls():
            return int(page.evaluate("Number(document.body.dataset.polls || 0)"))

        def next_poll(timeout=20):
            start, n = time.time(), polls()
            while polls() <= n:
                if time.time() - start > timeout:
                    raise SystemExit(f"no poll in {timeout}s on {page.url}; errors: {errors}")
                page.wait_for_timeout(100)

        # The missions list, opened with the token in the address (which the page then removes).
        page.goto(f"{url}/#/?token={token}")
        page.wait_for_selector(f"a[href='#/missions/{mission}']", timeout=20000)
        seen["token_left_in_address"] = token in page.url
        page.screenshot(path=out / "missions.png", full_page=True)

        # One mission: every UAV on the map, and the map moves between two polls.
        page.goto(f"{url}/#/missions/{mission}")
        page.wait_for_selector("svg.map g.uav", timeout=20000)
        next_poll()
        positions = lambda: page.eval_on_selector_all("svg.map g.uav", "gs => gs.map(g => [g.dataset.uav, g.dataset.x, g.dataset.y])")
        first = positions()
        moved, tries = False, 0
        while not moved and tries < 40:
            next_poll()
            later = positions()
            moved = later != first
            tries += 1
        seen["uavs_on_map"] = len(first)
        seen["map_uavs_attr"] = int(page.get_attribute("svg.map", "data-uavs"))
        seen["task_points_on_map"] = page.locator("svg.map circle.task").count()
        seen["map_moved"] = moved
        seen["queue_heading"] = page.locator("h3", has_text="U0's queue").count()
        imaged = page.eval_on_selector_all("svg.map circle.task:not([data-state='unseen'])", "cs => cs.map(c => Number(c.dataset.task))")
        page.screenshot(path=out / "mission.png", full_page=True)

        # A task point already imaged: its sphere's grid of cells, in each colouring, and its detections.
        task = imaged[0] if imaged else 0
        seen["sphere_task"] = task
        page.goto(f"{url}/#/missions/{mission}/tasks/{task}")
        page.wait_for_selector("svg.grid rect.cell", timeout=20000)
        next_poll()
        seen["sphere_detection_rows"] = page.locator("div.scroll tbody tr").count()
        seen["grid_cells"] = page.locator("svg.grid rect.cell").count()
        seen["grid_cells_attr"] = int(page.get_attribute("svg.grid", "data-cells"))
        for mode in ("captured", "c_coarse", "q_final", "weight"):
            page.select_option("select", mode)
        page.select_option("select", "c_coarse")
        # A screened cell's picture, drawn by U0 and fetched with the token.
        page.wait_for_selector("svg.grid rect.cell[data-screened='1']", timeout=20000)
        page.locator("svg.grid rect.cell[data-screened='1']").first.click()
        page.wait_for_function("() => { const i = document.querySelector('img.evidence'); return i && i.complete && i.naturalWidth > 0; }", timeout=20000)
        seen["picture"] = page.eval_on_selector("img.evidence", "i => ({width: i.naturalWidth, height: i.naturalHeight, view: i.dataset.view})")
        page.screenshot(path=out / "sphere.png", full_page=True)

        # The jobs list and the training job: its reward curve grows between two polls.
        page.goto(f"{url}/#/jobs")
        page.wait_for_selector(f"a[href='#/jobs/{job}']", timeout=20000)
        page.goto(f"{url}/#/jobs/{job}")
        curve = "svg.chart[data-metric='charts/episodic_return']"
        page.wait_for_selector(curve, timeout=20000)
        next_poll()
        before = int(page.get_attribute(curve, "data-points"))
        after, tries = before, 0
        while after <= before and tries < 120:
            next_poll()
            after = int(page.get_attribute(curve, "data-points"))
            tries += 1
        seen["curve_points"] = [before, after]
        page.screenshot(path=out / "job.png", full_page=True)
        browser.close()
    seen["console_errors"] = errors
    print(json.dumps(seen))


if __name__ == "__main__":
    if len(sys.argv) != 6:
        raise SystemExit(__doc__)
    main(*sys.argv[1:])
