"""Looks at a mission report as a person would: the HTML in headless Chromium (Debian's package,
through Playwright), the PDF page by page with PDFium (pypdfium2).

    report_check.py html FILE OUT_DIR   # full-page screenshot OUT_DIR/report.png; counts pictures
                                        # that loaded, failed requests and console errors
    report_check.py pdf FILE OUT_DIR    # each page rendered to OUT_DIR/page-N.png; counts the
                                        # image objects on the pages and the pages' text

Prints one JSON line of what it found; exits non-zero with the reason on the first failure.
"""

import json
import os
import sys
from pathlib import Path

CHROMIUM = os.environ.get("CHROMIUM", "/usr/bin/chromium")


def check_html(path, out):
    from playwright.sync_api import sync_playwright

    if not os.path.exists(CHROMIUM):
        sys.exit(f"no Chromium at {CHROMIUM}: tests/setup.sh installs Debian's chromium package (or set CHROMIUM)")
    errors, requests = [], []
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=["--no-sandbox"])
        page = browser.new_page(viewport={"width": 1100, "height": 900})
        page.on("console", lambda m: errors.append(f"console {m.type}: {m.text}") if m.type == "error" else None)
        page.on("pageerror", lambda e: errors.append(f"uncaught: {e}"))
        # Anything the page fetches beyond itself and its data: URIs is a resource outside the file.
        page.on("request", lambda r: requests.append(r.url) if not r.url.startswith(("data:", "file:")) else None)
        page.goto(Path(path).resolve().as_uri())
        page.wait_for_load_state("load")
        images = page.eval_on_selector_all(
            "section.defect img", "imgs => imgs.map(i => [i.complete && i.naturalWidth > 0, i.naturalWidth, i.naturalHeight])"
        )
        found = {
            "images": len(images),
            "loaded": sum(1 for ok, _, _ in images if ok),
            "widths": sorted({w for _, w, _ in images}),
            "defects": page.locator("section.defect").count(),
            "map_svg": page.locator("div.map svg").count(),
            "outside_requests": requests,
            "errors": errors,
        }
        page.screenshot(path=Path(out) / "report.png", full_page=True)
        browser.close()
    print(json.dumps(found))


def check_pdf(path, out):
    import pypdfium2 as pdfium
    import pypdfium2.raw as raw

    pdf = pdfium.PdfDocument(path)
    images, text = 0, []
    for k in range(len(pdf)):
        page = pdf[k]
        images += sum(1 for _ in page.get_objects(filter=[raw.FPDF_PAGEOBJ_IMAGE], max_depth=8))
        text.append(page.get_textpage().get_text_range())
        page.render(scale=1.5).to_pil().save(Path(out) / f"page-{k + 1}.png")
    print(json.dumps({"pages": len(pdf), "images": images, "text": "\n".join(text)}))


if __name__ == "__main__":
    checks = {"html": check_html, "pdf": check_pdf}
    if len(sys.argv) != 4 or sys.argv[1] not in checks:
        sys.exit(__doc__)
    Path(sys.argv[3]).mkdir(parents=True, exist_ok=True)
    checks[sys.argv[1]](sys.argv[2], sys.argv[3])
