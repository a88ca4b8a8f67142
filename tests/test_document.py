"""Reports as documents: verdict cells, column alignment, the table of contents, scrolling tables."""

import pytest

from lgcf.analysis.colours import PALETTE, controller_colour
from lgcf.analysis.document import Document, Section, Table, Verdict, html_page, markdown, text_columns
from lgcf.position.registry import CONTROLLERS

TABLE = Table("runs", ["controller", "max dP (m)", "share", "meets"],
              [["pi", "1.126", "12 %", Verdict("no", False)], ["lqi", "-", "n/a", Verdict("yes", True)],
               ["empc", "2.5e-03", "-", Verdict("stopped", "warn")]])


def test_verdicts_keep_their_text_and_grade():
    assert [str(c[-1]) for c in TABLE.rows] == ["no", "yes", "stopped"]
    assert [c[-1].grade for c in TABLE.rows] == ["bad", "good", "warn"]
    with pytest.raises(ValueError, match="grade = 'red'"):
        Verdict("x", "red")


def test_text_columns_are_left_and_numbers_right_aligned():
    assert text_columns(TABLE) == [True, False, False, True]
    md = markdown(Document("t", "m", [Section("Runs", [TABLE])]), "r.html")
    assert "| --- | ---: | ---: | --- |" in md
    page = html_page(Document("t", "m", [Section("Runs", [TABLE])]))
    assert "<td class='text'>pi</td><td>1.126</td><td>12 %</td><td class='text bad'>no</td>" in page
    assert "<td class='text good'>yes</td>" in page and "<td class='text warn'>stopped</td>" in page


def test_contents_link_every_section_and_tables_scroll_in_their_box():
    doc = Document("t", "m", [Section("The paper's claims", [TABLE]), Section("Results")])
    page = html_page(doc)
    assert "<a href='#s1'>The paper&#x27;s claims</a>" in page and "<h2 id='s2'>2. Results</h2>" in page
    assert "<div class='scroll'><table>" in page and ".scroll{overflow-x:auto" in page
    assert "1. [The paper's claims](#1-the-papers-claims)" in markdown(doc, "r.html")


def test_each_controller_has_its_own_colour():
    colours = [controller_colour(c) for c in CONTROLLERS]
    assert len(set(colours)) == len(colours) and set(colours) <= set(PALETTE)
    assert controller_colour("Reference (rover)") is None
