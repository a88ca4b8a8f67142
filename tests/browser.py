"""Loading an HTML report in headless Chromium (from the OS packages) for the browser tests."""

import shutil

import matplotlib.image
import numpy as np

ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
        "--disable-sync", "--no-first-run"]


def load(page_file, screenshot):
    """Open ``page_file``, wait for its plots; returns (console and page errors, {plot id: (traces in its
    data, trace elements drawn)}, the screenshot's pixel standard deviation)."""
    from playwright.sync_api import sync_playwright

    errors = []
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=shutil.which("chromium"), args=ARGS)
        page = browser.new_page(viewport={"width": 1200, "height": 900})
        page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.goto(page_file.as_uri())
        page.wait_for_function("document.querySelectorAll('.plot .js-plotly-plot').length > 0")
        plots = page.evaluate("Array.from(document.querySelectorAll('.js-plotly-plot')).map(p => [p.id, "
                              "p.data.length, p.querySelectorAll('.trace, .hm').length])")
        page.screenshot(path=str(screenshot))
        browser.close()
    pixels = matplotlib.image.imread(screenshot)
    return errors, {i: (n, drawn) for i, n, drawn in plots}, float(np.std(pixels[..., :3]))
