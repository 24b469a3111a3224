"""The offline check of the built book flags network resources and accepts local ones."""
import importlib.util
import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
spec = importlib.util.spec_from_file_location("check_offline_html", ROOT / "tools" / "check_offline_html.py")
check = importlib.util.module_from_spec(spec)
spec.loader.exec_module(check)


def _site(tmp_path, body):
    (tmp_path / "index.html").write_text("<html><head></head><body>ok</body></html>")
    (tmp_path / "page.html").write_text(f"<html><head>{body}</head><body></body></html>")
    return tmp_path


def test_flags_cdn_stylesheet_and_script(tmp_path):
    site = _site(tmp_path, '<link rel="stylesheet" href="https://cdn.example/x.css">'
                           '<script src="//cdn.example/y.js"></script>')
    problems = check.external_resources(site)
    assert len(problems) == 2 and "x.css" in problems[0] and "y.js" in problems[1]


def test_accepts_local_and_data_resources_and_plain_links(tmp_path):
    site = _site(tmp_path, '<link rel="stylesheet" href="_static/a.css"><script src="_static/mathjax/tex-mml-chtml.js">'
                           '</script><img src="data:image/png;base64,AAAA"><a href="https://doi.org/x">paper</a>'
                           '<link rel="canonical" href="https://example.org/">')
    assert check.external_resources(site) == []


def test_missing_build_is_an_error(tmp_path):
    assert check.main([str(tmp_path)]) == 1


# ---------------------------------------------------------------------------
# readability: link texts, captioned figures, blocks that scroll sideways
# ---------------------------------------------------------------------------

def _pages(tmp_path, pages: dict):
    """A small site: index.html (a redirect, as Jupyter Book writes it) and the given pages under book/."""
    (tmp_path / "index.html").write_text('<meta http-equiv="Refresh" content="0; url=book/a.html" />')
    (tmp_path / "book").mkdir()
    for name, body in pages.items():
        (tmp_path / "book" / name).write_text(f"<html><head></head><body><article>{body}</article></body></html>")
    return tmp_path


def test_link_texts_with_latex_source_are_flagged_under_the_page_they_name(tmp_path):
    site = _pages(tmp_path, {
        "a.html": '<a class="reference internal" href="b.html">Where in \\tau learning pays</a>'
                  '<a class="reference internal" href="#x">Fig. 5: <span>$x$</span></a>'
                  '<a class="reference internal" href="b.html#s">Where learning pays</a>'
                  '<a class="reference external" href="https://x.org">\\tau outside</a>',
        "b.html": '<a class="reference internal nav-link" href="#top">Where in \\(\\tau\\) learning pays</a>'
                  '<a class="reference internal" href="b.html">Where in \\tau learning pays</a>'})
    found = check.link_text_problems(site)
    assert sorted(found) == ["book/a.html", "book/b.html"]
    assert len(found["book/a.html"]) == 1 and "'Fig. 5: $x$'" in found["book/a.html"][0]
    texts = found["book/b.html"]
    assert len(texts) == 2 and "(on 2 pages)" in texts[1] and "(on book/b.html)" in texts[0]


def test_plain_link_texts_pass(tmp_path):
    site = _pages(tmp_path, {"a.html": '<a class="reference internal" href="a.html">The limit tau to 0</a>'})
    assert check.link_text_problems(site) == {}


def test_figures_must_sit_in_a_captioned_figure(tmp_path):
    img = '<img src="../_images/x.png" alt="fig">'
    site = _pages(tmp_path, {
        "bare.html": f'<div class="cell_output">{img}</div>',
        "no_caption.html": f"<figure>{img}</figure>",
        "captioned.html": f"<figure>{img}<figcaption><p>Fig. 1: what to see</p></figcaption></figure>",
        "animation.html": f'<div class="animation">{img}</div>',
        "mixed.html": f"<figure>{img}<figcaption>ok</figcaption></figure><p>{img}</p>"})
    found = check.uncaptioned_figures(site)
    assert sorted(found) == ["book/bare.html", "book/mixed.html", "book/no_caption.html"]
    assert found["book/mixed.html"] == ["1 of 2 images without a captioned figure (first: 'fig')"]


def test_prose_showing_latex_source_is_flagged_and_typeset_math_and_code_pass(tmp_path):
    site = _pages(tmp_path, {
        "glued.html": '<p>gains 0.05 in $\\langle R_{tot}\\rangle$ over the table, at $\\tau$ = 0.3</p>'
                      '<p>and again at \\beta = 0</p>',
        "typeset.html": '<p>gains <span class="math notranslate nohighlight">\\(\\langle R\\rangle\\)</span> at '
                        '\\(\\tau\\)</p>'.replace("at \\(\\tau\\)", "at tau")
                        + '<pre>label = r"$\\beta$"</pre><code>"\\tau"</code><script>x = "$\\tau$"</script>'
                        '<div class="math">\\[\\frac{1}{2}\\]</div><p>costs $5 and 10 $ in all</p>'})
    found = check.raw_latex_in_prose(site)
    assert sorted(found) == ["book/glued.html"]
    assert found["book/glued.html"][0].startswith("2 passages of prose show LaTeX source"), found
    assert "langle" in found["book/glued.html"][0]


def test_pending_pages_are_notes_and_the_list_can_only_shrink():
    found = {"figures": {"book/a.html": ["1 of 1 images"], "book/b.html": ["2 of 2 images"]},
             "links": {"book/a.html": ["a link"]}}
    pending = {"book/a.html": {"figures"}, "book/c.html": {"figures", "overflow"}}
    problems, notes = check.readability_problems(found, pending)
    assert notes == ["book/a.html: figures: 1 of 1 images"]
    # b is not pending; a is pending for figures only; c passes a check it is listed for; overflow did not run
    assert problems == ["book/b.html: figures: 2 of 2 images",
                        "book/c.html: passes the figures check now: remove it from PENDING in "
                        "tools/check_offline_html.py",
                        "book/a.html: links: a link"]
    with pytest.raises(ValueError, match="check: must be one of"):
        check.readability_problems({"colour": {}}, pending)


def test_every_pending_entry_names_a_check_and_a_chapter_of_the_book():
    toc = (ROOT / "_toc.yml").read_text()
    for page, checks in check.PENDING.items():
        assert checks and checks <= set(check.READABILITY_CHECKS), page
        assert f"file: {page.removesuffix('.html')}" in toc, page


@pytest.mark.browser
def test_blocks_that_scroll_sideways_are_found_in_the_browser(tmp_path):
    chromium = Path("/usr/bin/chromium")
    if not chromium.exists():
        if os.environ.get("CI"):
            pytest.fail(f"{chromium} is missing (Debian package 'chromium'); CI must run the browser tests")
        pytest.skip(f"{chromium} is missing (Debian package 'chromium')")
    from playwright.sync_api import sync_playwright

    column = '<div style="width: 400px">{}</div>'
    wide_pre = "<pre style='overflow: auto'>" + "x" * 200 + "</pre>"
    short_pre = "<pre style='overflow: auto'>short</pre>"
    wide_output = ('<div class="cell_output"><div class="output" style="overflow-x: auto">'
                   '<table style="width: 900px"><tr><td>wide</td></tr></table></div></div>')
    hidden = "<details><summary>solution</summary>" + wide_pre + "</details>"
    site = _pages(tmp_path, {"wide.html": column.format(wide_pre + short_pre),
                             "output.html": column.format(wide_output),
                             "dropdown.html": column.format(hidden),
                             "fits.html": column.format(short_pre)})
    with sync_playwright() as pw:
        browser = check.launch(pw, chromium)
        try:
            found = check.overflowing_blocks(site, browser, width=800)
            narrow = check.overflowing_blocks(site, browser, width=800, pages=[site / "book" / "fits.html"])
        finally:
            browser.close()
    assert sorted(found) == ["book/dropdown.html", "book/output.html", "book/wide.html"]
    assert found["book/wide.html"][0].startswith("1 of 2 code and output blocks scroll sideways at 800 px")
    assert "<div>" in found["book/output.html"][0]
    assert narrow == {}


# ---------------------------------------------------------------------------
# the whole checker on a planted fault: it cannot pass silently
# ---------------------------------------------------------------------------

PLANTED = ('<a class="reference internal" href="planted.html">Where $\\tau$ pays</a>'
           '<div class="cell_output"><img src="../_images/bare.png" alt="bare figure"></div>'
           '<div style="width: 400px"><pre style="overflow: auto">' + "x" * 400 + "</pre></div>")


def _planted_site(tmp_path):
    return _pages(tmp_path, {"planted.html": PLANTED})


def _planted_findings(capsys, argv) -> tuple[int, list[str]]:
    status = check.main(argv)
    err = capsys.readouterr().err.splitlines()
    return status, [line for line in err if "book/planted.html" in line]


def test_the_checker_fails_on_a_planted_link_and_figure(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(check, "find_chromium", lambda require: None)
    status, found = _planted_findings(capsys, [str(_planted_site(tmp_path))])
    assert status == 1
    assert any(": links: a link shows LaTeX source 'Where $" in line for line in found), found
    assert any(": figures: 1 of 1 images without a captioned figure (first: 'bare figure')" in line
               for line in found), found


def test_require_browser_fails_without_chromium(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(check, "CHROMIUM", str(tmp_path / "no-chromium"))
    assert check.main([str(_planted_site(tmp_path)), "--require-browser"]) == 1
    assert "chromium is not installed at" in capsys.readouterr().err


@pytest.mark.browser
def test_the_checker_finds_a_planted_wide_block_in_chromium(tmp_path, capsys):
    if not Path(check.CHROMIUM).exists():
        if os.environ.get("CI"):
            pytest.fail(f"{check.CHROMIUM} is missing (Debian package 'chromium'); CI must run the browser tests")
        pytest.skip(f"{check.CHROMIUM} is missing (Debian package 'chromium')")
    site = _planted_site(tmp_path)
    status, found = _planted_findings(capsys, [str(site), "--require-browser",
                                               "--screenshots", str(tmp_path / "shots")])
    assert status == 1
    overflow = [line for line in found if ": overflow: " in line]
    assert len(overflow) == 1 and "1 of 2 code and output blocks scroll sideways at 1366 px" in overflow[0], found
    assert sum(": links: " in line or ": figures: " in line for line in found) == 2, found
