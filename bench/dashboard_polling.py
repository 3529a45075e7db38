"""The dashboard's polling cost on a running U0: requests per second per open page and the share of
one core U0 spends, with no page open and with one page open on each view, each over the same span.

    dashboard_polling.py URL TOKEN MISSION JOB U0_PID [SECONDS]

Prints one table row per case (markdown).
"""

import os
import sys
import time

from playwright.sync_api import sync_playwright

TICK = os.sysconf("SC_CLK_TCK")


def cpu_seconds(pid):
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICK  # utime + stime


def main(url, token, mission, job, pid, seconds="30"):
    span = float(seconds)
    rows = []

    def measure(name, page=None, route=None):
        requests = []
        if page is not None:
            page.on("request", lambda r: requests.append(r.url) if "/ui/" not in r.url else None)
            page.goto(f"{url}/#{route}")
            page.wait_for_timeout(3000)  # settle: first fetches, spec
            requests.clear()
        c0, t0 = cpu_seconds(pid), time.time()
        if page is not None:
            page.wait_for_timeout(span * 1000)
        else:
            time.sleep(span)
        c1, t1 = cpu_seconds(pid), time.time()
        rows.append((name, len(requests) / (t1 - t0), (c1 - c0) / (t1 - t0)))

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=os.environ.get("CHROMIUM", "/usr/bin/chromium"), headless=True, args=["--no-sandbox"])
        measure("no page open")
        for name, route in [("missions list", "/"), ("mission (map, queue)", f"/missions/{mission}"),
                            ("task point sphere", f"/missions/{mission}/tasks/0"), ("training job curves", f"/jobs/{job}")]:
            page = browser.new_page()
            page.goto(f"{url}/#/?token={token}")
            measure(name, page, route)
            page.close()
        measure("no page open, again")
        browser.close()
    base = (rows[0][2] + rows[-1][2]) / 2
    print(f"| view | requests/s | U0 CPU (share of one core) | added by the page |")
    print(f"|---|---|---|---|")
    for name, rps, cpu in rows:
        print(f"| {name} | {rps:.2f} | {cpu:.3f} | {cpu - base:+.3f} |")


if __name__ == "__main__":
    if len(sys.argv) not in (6, 7):
        raise SystemExit(__doc__)
    main(*sys.argv[1:6], *(sys.argv[6:7] or []))
