"""Loading an HTML report in headless Chromium (from the OS packages) for the browser tests, and what a reader
sees of it: console errors, the plots drawn, tables cut off, the verdicts' colours, alignment, titles."""

import shutil

import matplotlib.image
import numpy as np

ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
        "--disable-sync", "--no-first-run"]
WIDTH = 1000  # narrower than the page's widest tables, so that a table that does not scroll is cut
TIMEOUT_MS = 120_000  # for loading and drawing a page on a loaded machine (a few seconds on a quiet one)

# run in the page: what its reader sees
LOOK = """() => {
  const page = document.documentElement.clientWidth;
  const tables = Array.from(document.querySelectorAll('table')).map(t => {
    const box = t.parentElement, style = getComputedStyle(box);
    const scrolls = ['auto', 'scroll'].includes(style.overflowX);
    return {caption: t.caption ? t.caption.textContent : '', scrolls: scrolls,
            wider: t.scrollWidth > box.clientWidth + 1,
            cut: box.getBoundingClientRect().right > page + 1 || (t.scrollWidth > box.clientWidth + 1 && !scrolls)};
  });
  const verdicts = Array.from(document.querySelectorAll('td.good, td.warn, td.bad')).map(td => [
    td.classList.contains('good') ? 'good' : td.classList.contains('bad') ? 'bad' : 'warn',
    getComputedStyle(td).color, td.textContent]);
  const plain = getComputedStyle(document.querySelector('td:not(.good):not(.warn):not(.bad)')).color;
  const aligned = Array.from(document.querySelectorAll('td')).map(td => [td.classList.contains('text'),
    getComputedStyle(td).textAlign, td.textContent]);
  const plots = Array.from(document.querySelectorAll('.js-plotly-plot')).map(p => [p.id, p.data.length,
    p.querySelectorAll('.trace, .hm').length, (p.layout.title && p.layout.title.text) || '',
    (p.layout.yaxis && p.layout.yaxis.type) || '']);
  const captions = Array.from(document.querySelectorAll('figcaption')).map(c => c.textContent);
  const toc = Array.from(document.querySelectorAll('nav.toc a')).map(a => [a.textContent,
    !!document.getElementById(a.getAttribute('href').slice(1))]);
  return {tables, verdicts, plain, aligned, plots, captions, toc,
          page_scrolls: document.documentElement.scrollWidth > page + 1};
}"""


def inspect(page_file, screenshot) -> dict:
    """Open ``page_file`` at :data:`WIDTH` px, wait for its plots, take a full-page screenshot; returns what
    :data:`LOOK` finds (tables, verdicts, plain text colour, cell alignment, plots as {id: (traces in its data,
    trace elements drawn, title, y axis type)}, figure captions, the table of contents), the console and page
    ``errors`` and the screenshot's pixel standard deviation (``contrast``)."""
    from playwright.sync_api import sync_playwright

    errors = []
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=shutil.which("chromium"), args=ARGS)
        page = browser.new_page(viewport={"width": WIDTH, "height": 900})
        page.set_default_timeout(TIMEOUT_MS)
        page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.goto(page_file.as_uri())
        page.wait_for_function("document.querySelectorAll('.plot .js-plotly-plot').length"
                               " === document.querySelectorAll('figure.plot').length")
        look = page.evaluate(LOOK)
        page.screenshot(path=str(screenshot))
        browser.close()
    pixels = matplotlib.image.imread(screenshot)
    look["plots"] = {i: (n, drawn, title, axis) for i, n, drawn, title, axis in look["plots"]}
    return {**look, "errors": errors, "contrast": float(np.std(pixels[..., :3]))}


def check_reader_view(look: dict, plots: bool = True) -> None:
    """What every report must show its reader: no error, no table cut off (a wide one scrolls inside the
    page), verdicts coloured apart from the plain text (good and bad in different colours), text columns
    left-aligned and numbers right-aligned, every plot drawn (and some, with ``plots``), distinct plot titles
    and figure captions, a table of contents whose links land, a page that is not blank."""
    assert look["errors"] == []
    assert not look["page_scrolls"]
    assert [t["caption"] for t in look["tables"] if t["cut"]] == []
    assert all(t["scrolls"] for t in look["tables"] if t["wider"])
    colours = {grade: {c for g, c, _ in look["verdicts"] if g == grade} for grade in ("good", "warn", "bad")}
    assert look["verdicts"] and all(look["plain"] not in c for c in colours.values())
    assert all(len(c) <= 1 for c in colours.values()) and not (colours["good"] & colours["bad"])
    assert all((align == "left") == text for text, align, _ in look["aligned"])
    assert (bool(look["plots"]) or not plots) and all(drawn >= 1 for _, drawn, _, _ in look["plots"].values())
    titles = [title for _, _, title, _ in look["plots"].values()]
    assert all(titles) and len(set(titles)) == len(titles)
    assert len(set(look["captions"])) == len(look["captions"])
    assert look["toc"] and all(ok for _, ok in look["toc"])
    assert look["contrast"] > 0.05
