"""Check that the built HTML book works offline.

1. No page loads a script, stylesheet, image or font from the network (links a
   reader may click are fine): every ``src``/``href`` of ``<script>``, ``<link>``,
   ``<img>``, ``<source>``, ``<iframe>`` is relative or ``data:``.
2. In headless Chromium (Debian's ``chromium`` package, started with the
   network features off), a chapter with equations renders them with the local
   MathJax (``mjx-container`` elements appear) and shows its figures.
3. On every page holding a kernel-free explorer (:mod:`lagpair.plots.widgets.static`),
   opened in Chromium through Playwright with every network request aborted,
   each slider is moved by keyboard and the explorer's text and figure must
   change; two screenshots per explorer (before, after) go to ``--screenshots``
   (default ``_build/screenshots``).
4. The book stays readable (:func:`readability_problems`): (a) no internal link
   (``a.reference.internal``, the cross-references and the tables of contents)
   shows a ``$`` or a backslash, i.e. LaTeX source, in its text; (b) every figure
   image of a page sits inside a captioned figure (``figure`` with a
   ``figcaption``); (c) in Chromium at the page width :data:`PAGE_WIDTH`, no
   ``pre`` or cell-output block scrolls horizontally; (d) no prose shows LaTeX source (a ``$`` before a
   TeX command, or a TeX command such as ``\\tau`` outside the typeset math, code and scripts): glued
   Markdown with math must be pasted as MyST (``{glue:md}`key:myst```). The pages of
   :data:`PENDING` are reported without failing. With ``--require-browser`` the browser checks, (c) among
   them, run in :data:`CHROMIUM` and its absence is a failure; without it they run in a ``chromium`` found on
   the PATH, or are skipped.

Usage: python tools/check_offline_html.py _build/html [--require-browser] [--screenshots DIR]
Exit status 1 on any failure, with one line per problem.
"""
from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import sys
import tempfile
from html.parser import HTMLParser
from pathlib import Path

#: Pages that fail a readability check (point 4) today, with the checks they fail: they are being rewritten
#: (plain-text section titles, captioned figures, tables instead of wide text). The tool prints what it finds on
#: them without failing, and fails when one of them passes a check it is listed for, so that this list can only
#: shrink. Keys are pages relative to the HTML folder; a links entry names the page whose titles the links show.
PENDING: dict[str, set] = {}
#: The readability checks of point 4, by the names PENDING uses.
READABILITY_CHECKS = ("links", "figures", "overflow", "latex")
#: The viewport width (CSS px) at which no block may scroll sideways: the most common laptop screen. The book's
#: column is then 753 px wide and holds 85 characters of code (at 1,200 px the contents sidebar takes its share
#: and 69 fit), so code lines of at most 80 characters fit.
PAGE_WIDTH = 1366
#: The blocks that must not scroll sideways: preformatted text (code, printed output), a cell's outputs and tables.
OVERFLOW_BLOCKS = "pre, div.cell_output, div.cell_output > div.output, .pst-scrollable-table-container"

#: Debian's chromium, the browser the checks need with ``--require-browser`` (CI installs the package).
CHROMIUM = "/usr/bin/chromium"
#: Chromium started without the features that reach the network on their own (updates, sync, field trials).
LAUNCH_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
               "--disable-sync", "--no-first-run"]

RESOURCE_TAGS = {"script": "src", "link": "href", "img": "src", "source": "src", "iframe": "src", "embed": "src"}
#: loaded only when a reader presses a "launch" button, which needs the network anyway
LAZY_OK = ("https://unpkg.com/thebe@",)


class _Resources(HTMLParser):
    def __init__(self):
        super().__init__()
        self.urls: list[tuple[str, str]] = []

    def handle_starttag(self, tag, attrs):
        attr = RESOURCE_TAGS.get(tag)
        if attr is None:
            return
        d = dict(attrs)
        if tag == "link" and d.get("rel") not in ("stylesheet", "preload", "icon", "modulepreload"):
            return
        if d.get(attr):
            self.urls.append((tag, d[attr]))


def external_resources(html_dir: Path) -> list[str]:
    problems = []
    for page in sorted(html_dir.rglob("*.html")):
        parser = _Resources()
        parser.feed(page.read_text(errors="replace"))
        for tag, url in parser.urls:
            if re.match(r"^(https?:)?//", url) and not url.startswith(LAZY_OK):
                problems.append(f"{page.relative_to(html_dir)}: <{tag}> loads {url}")
    return problems


def browser_check(html_dir: Path, chromium: str) -> list[str]:
    problems = []
    pages = [p for p in sorted(html_dir.rglob("*.html")) if "math notranslate" in p.read_text(errors="replace")]
    if not pages:
        return ["no page with equations found"]
    page = next((p for p in pages if p.name.startswith("05_")), pages[0])
    with tempfile.TemporaryDirectory() as profile:
        cmd = [chromium, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
               "--disable-background-networking", "--disable-component-update", "--disable-sync",
               f"--user-data-dir={profile}", "--virtual-time-budget=15000", "--dump-dom", page.as_uri()]
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=180)
    dom = proc.stdout
    n_math = dom.count("<mjx-container")
    n_img = len(re.findall(r"<img[^>]+src=\"(data:image|\.\./_images/)", dom))
    if proc.returncode != 0 or not dom:
        problems.append(f"chromium failed on {page.name}: exit {proc.returncode}: {proc.stderr.strip()[:200]}")
    elif n_math == 0:
        problems.append(f"{page.name}: MathJax rendered no equation offline")
    if n_img == 0 and not problems:
        problems.append(f"{page.name}: no figure shown")
    print(f"{page.relative_to(html_dir)}: {n_math} equations rendered by local MathJax, {n_img} figures")
    return problems


def _soup(path: Path):
    from bs4 import BeautifulSoup

    return BeautifulSoup(path.read_text(errors="replace"), "html.parser")


def _pages(html_dir: Path) -> list[Path]:
    """The book's pages: every HTML file but the index of terms, the search page and redirects (the root
    ``index.html`` of a Jupyter Book only forwards to the first page)."""
    return [p for p in sorted(html_dir.rglob("*.html")) if p.name not in ("genindex.html", "search.html")
            and 'http-equiv="Refresh"' not in p.read_text(errors="replace")[:2000]]


def _key(html_dir: Path, path: Path) -> str:
    return path.resolve().relative_to(html_dir.resolve()).as_posix()


def _snippet(text: str, n: int = 60) -> str:
    text = " ".join(text.split())
    return text if len(text) <= n else text[: n - 3] + "..."


def link_text_problems(html_dir: Path) -> dict[str, list[str]]:
    """Internal links (``a.reference.internal``) whose text holds a ``$`` or a backslash: LaTeX source shown as
    text, from a section title with math or a cross-reference to one.  Keyed by the page linked to (the page whose
    title the text is: the place to fix it), each finding once with the pages that show it."""
    html_dir = Path(html_dir).resolve()
    shown: dict[tuple[str, str], list[str]] = {}
    for path in _pages(html_dir):
        for a in _soup(path).select("a.reference.internal"):
            text = " ".join(a.get_text().split())
            if "$" not in text and "\\" not in text:
                continue
            href = a.get("href", "").split("#")[0]
            target = (path.parent / href).resolve() if href else path
            try:
                target_key = _key(html_dir, target)
            except ValueError:  # a link out of the book's folder
                target_key = href
            shown.setdefault((target_key, text), []).append(_key(html_dir, path))
    out: dict[str, list[str]] = {}
    for (target, text), pages in sorted(shown.items()):
        where = sorted(set(pages))
        on = where[0] if len(where) == 1 else f"{len(where)} pages"
        out.setdefault(target, []).append(f"a link shows LaTeX source {text!r} (on {on})")
    return out


def _articles(html_dir: Path):
    """(page key, the page's article element, or the whole page without one) for every page of the book."""
    html_dir = Path(html_dir).resolve()
    for path in _pages(html_dir):
        soup = _soup(path)
        yield _key(html_dir, path), soup.select_one("article") or soup


def uncaptioned_figures(html_dir: Path) -> dict[str, list[str]]:
    """Figure images not inside a captioned figure: every ``img`` of a page's article (cell outputs and prose)
    must sit in a ``figure`` that has a ``figcaption``; the frames of a JavaScript animation are not figures."""
    out: dict[str, list[str]] = {}
    for key, article in _articles(html_dir):
        bare = []
        for img in article.find_all("img"):
            if img.find_parent("div", class_="animation") is not None:
                continue
            figure = img.find_parent("figure")
            if figure is None or figure.find("figcaption") is None:
                bare.append(img.get("alt") or _snippet(img.get("src", ""), 40))
        if bare:
            out[key] = [f"{len(bare)} of {len(article.find_all('img'))} images without a "
                                         f"captioned figure (first: {bare[0]!r})"]
    return out


#: TeX source shown as text: a ``$`` followed by a TeX command, or a command of the book's symbols.
_RAW_TEX = re.compile(r"\$[^$\n]{0,40}\\[A-Za-z]+|\\(tau|beta|lambda|langle|rangle|sigma|mathrm|frac|parallel"
                      r"|perp|delta|infty|approx|le|ge|times|pm)\b")
#: Elements whose text may hold TeX or backslashes: the math MathJax typesets, code, scripts and styles.
_TEX_OK = ("script", "style", "pre", "code", "math")


def raw_latex_in_prose(html_dir: Path) -> dict[str, list[str]]:
    """Prose whose text shows LaTeX source (:data:`_RAW_TEX`) outside the math MathJax typesets
    (``span.math``/``div.math``), code and scripts: Markdown pasted without its math, e.g. a glued Markdown
    value pasted as CommonMark.  Keyed by page, one finding per page with the count and the first snippet."""
    out: dict[str, list[str]] = {}
    for key, article in _articles(html_dir):
        hits = []
        for text in article.find_all(string=True):
            if any(p.name in _TEX_OK or "math" in (p.get("class") or []) for p in text.parents):
                continue
            m = _RAW_TEX.search(text)
            if m:
                hits.append(text[max(0, m.start() - 20): m.end() + 20])
        if hits:
            out[key] = [f"{len(hits)} passages of prose show LaTeX source (first: "
                                         f"{_snippet(hits[0])!r})"]
    return out


#: Runs in the page: waits until MathJax (when the page loads it) has typeset the equations, which widens lines.
_TYPESET_JS = """async () => {
  if (window.MathJax && MathJax.startup && MathJax.startup.promise) { await MathJax.startup.promise; }
  return true;
}"""
#: Runs in the page: open every dropdown, then list the blocks of OVERFLOW_BLOCKS wider than their box.
_OVERFLOW_JS = """(selector) => {
  document.querySelectorAll('details').forEach(d => { d.open = true; });
  const out = [];
  for (const el of document.querySelectorAll(selector)) {
    if (el.scrollWidth > el.clientWidth + 1) {
      out.push([el.tagName.toLowerCase(), el.scrollWidth, el.clientWidth, (el.innerText || '').slice(0, 200)]);
    }
  }
  return [out, document.querySelectorAll(selector).length];
}"""


def overflowing_blocks(html_dir: Path, browser, width: int = PAGE_WIDTH, pages=None) -> dict[str, list[str]]:
    """Blocks (:data:`OVERFLOW_BLOCKS`) that scroll horizontally, ``el.scrollWidth > el.clientWidth + 1``, on each
    page opened offline in ``browser`` (Playwright) at a viewport ``width`` px wide, after MathJax has typeset.
    ``pages``: the paths to open (default every page of the book)."""
    html_dir = Path(html_dir).resolve()
    out: dict[str, list[str]] = {}
    for path in (_pages(html_dir) if pages is None else pages):
        context = browser.new_context(offline=True, viewport={"width": int(width), "height": 900})
        try:
            page = context.new_page()
            page.goto(Path(path).resolve().as_uri(), wait_until="load")
            page.evaluate(_TYPESET_JS)
            wide, n = page.evaluate(_OVERFLOW_JS, OVERFLOW_BLOCKS)
        finally:
            context.close()
        if wide:
            tag, scroll, client, text = max(wide, key=lambda w: w[1] - w[2])
            out[_key(html_dir, Path(path))] = [
                f"{len(wide)} of {n} code and output blocks scroll sideways at {width} px (widest: <{tag}> "
                f"{scroll} px in {client} px, {_snippet(text)!r})"]
    return out


def readability_problems(found: dict[str, dict[str, list[str]]], pending=None) -> tuple[list[str], list[str]]:
    """Split the findings of the readability checks into problems and notes.

    ``found``: {check: {page: findings}} for the checks that ran (names of :data:`READABILITY_CHECKS`);
    ``pending``: {page: checks} (default :data:`PENDING`).  A finding on a page not pending for that check is a
    problem; one on a pending page a note; a pending (page, check) with no finding is a problem too (remove it
    from the list)."""
    pending = PENDING if pending is None else pending
    problems, notes = [], []
    for check, by_page in found.items():
        if check not in READABILITY_CHECKS:
            raise ValueError(f"check: must be one of {READABILITY_CHECKS}, got {check!r}")
        for page, findings in sorted(by_page.items()):
            into = notes if check in pending.get(page, ()) else problems
            into += [f"{page}: {check}: {f}" for f in findings]
        for page, checks in sorted(pending.items()):
            if check in checks and not by_page.get(page):
                problems.append(f"{page}: passes the {check} check now: remove it from PENDING in "
                                f"tools/check_offline_html.py")
    return problems, notes


def offline_page(browser, blocked: list):
    """A Playwright page that may load file: and data: URLs only; every other request is aborted and listed."""
    context = browser.new_context(offline=True, viewport={"width": 1200, "height": 900})

    def route(r):
        if r.request.url.startswith(("file:", "data:")):
            r.continue_()
        else:
            blocked.append(r.request.url)
            r.abort()

    context.route("**/*", route)
    page = context.new_page()
    errors = []
    page.on("pageerror", lambda err: errors.append(str(err)))
    page.errors = errors
    return page


#: keys pressed on each slider of a static explorer: a burst of arrows for beta, the far end for tau (toward
#: the other end where a slider starts at its maximum)
_MOVES = (("beta", ("ArrowRight",) * 12, ("ArrowLeft",) * 12), ("tau", ("End",), ("Home",)))
#: errors of the theme, not of the book: sphinx-thebe writes its `const THEBE_JS_URL` script twice in every page
_THEME_ERRORS = ("Identifier 'THEBE_JS_URL' has already been declared",)


def exercise_explorer(root, shots: Path, stem: str) -> tuple[list[str], list[str]]:
    """Move each enabled slider of one static explorer (a Playwright locator); screenshot it before and after.

    Returns (problems, texts): a problem where a move changed neither the text nor the
    figure; the text line before and after each move.
    """
    text, svg = root.locator(".lp-text"), root.locator(".lp-figure svg")
    if svg.count() == 0 or not svg.inner_html():
        return [f"{stem}: the explorer drew nothing"], [text.inner_text()]
    state = (text.inner_text(), svg.inner_html())
    texts, problems = [state[0]], []
    shots.mkdir(parents=True, exist_ok=True)
    root.screenshot(path=str(shots / f"{stem}_1.png"))
    for name, up, down in _MOVES:
        slider = root.locator(f"input.lp-{name}")
        if slider.is_disabled():
            continue
        keys = down if slider.input_value() == slider.get_attribute("max") else up
        slider.focus()
        for key in keys:
            slider.press(key)
        new = (text.inner_text(), svg.inner_html())
        texts.append(new[0])
        if new[0] == state[0] or new[1] == state[1]:
            problems.append(f"{stem}: moving the {name} slider did not change the "
                            f"{'text' if new[0] == state[0] else 'figure'}")
        state = new
    root.screenshot(path=str(shots / f"{stem}_2.png"))
    return problems, texts


def exercise_animation(root, shots: Path, stem: str) -> list[str]:
    """Move the frame slider of a matplotlib JavaScript animation (the flow of chapter 1, kernel-free) to its
    middle and its end; the frame shown must change.  Screenshots before and after."""
    slider, img = root.locator("input[type=range]").first, root.locator("img").first
    if slider.count() == 0 or img.count() == 0:
        return [f"{stem}: the animation has no frame slider or no frame"]
    shots.mkdir(parents=True, exist_ok=True)
    root.screenshot(path=str(shots / f"{stem}_1.png"))
    frames = [img.get_attribute("src")]
    top = int(slider.get_attribute("max") or 0)
    for value in (top // 2, top):
        slider.evaluate("(el, v) => { el.value = v; el.dispatchEvent(new Event('input')); }", str(value))
        frames.append(img.get_attribute("src"))
    root.screenshot(path=str(shots / f"{stem}_2.png"))
    return [] if len(set(frames)) == 3 else [f"{stem}: moving the frame slider did not change the frame"]


def static_explorers_check(html_dir: Path, chromium: str, shots: Path, browser=None) -> list[str]:
    """Exercise every static explorer of the built book offline (see the module's point 3).

    ``browser``: a Playwright browser to use (default: start chromium for this check).
    """
    if browser is None:
        from playwright.sync_api import sync_playwright

        with sync_playwright() as pw:
            own = launch(pw, chromium)
            try:
                return static_explorers_check(html_dir, chromium, shots, own)
            finally:
                own.close()
    pages = [p for p in sorted(html_dir.rglob("*.html"))
             if any(k in p.read_text(errors="replace") for k in ('class="lagpair-static"', 'class="animation"'))]
    problems, blocked, n = [], [], 0
    for path in pages:
        page = offline_page(browser, blocked)
        try:
            page.goto(path.as_uri())
            roots = page.locator(".lagpair-static")
            for i in range(roots.count()):
                stem = f"{path.stem}_{roots.nth(i).get_attribute('data-kind')}{i}"
                found, _ = exercise_explorer(roots.nth(i), shots, stem)
                problems += [f"{path.relative_to(html_dir)}: {p}" for p in found]
                n += 1
            anims = page.locator("div.animation")
            for i in range(anims.count()):
                found = exercise_animation(anims.nth(i), shots, f"{path.stem}_animation{i}")
                problems += [f"{path.relative_to(html_dir)}: {p}" for p in found]
                n += 1
            problems += [f"{path.relative_to(html_dir)}: script error {e}" for e in page.errors
                         if not e.startswith(_THEME_ERRORS)]
        finally:
            page.context.close()
    problems += [f"a page requested {url} (blocked: the book must work offline)" for url in sorted(set(blocked))]
    print(f"{n} static explorers and animations on {len(pages)} pages moved offline; screenshots in {shots}")
    return problems


def launch(pw, chromium: str = CHROMIUM):
    """Headless ``chromium`` (a path) through Playwright ``pw``, with :data:`LAUNCH_ARGS`."""
    return pw.chromium.launch(executable_path=str(chromium), args=LAUNCH_ARGS)


def find_chromium(require: bool) -> str | None:
    """The browser to check with: :data:`CHROMIUM` when ``require`` (None if it is missing), else the first
    ``chromium`` or ``chromium-browser`` on the PATH."""
    if require:
        return CHROMIUM if Path(CHROMIUM).is_file() else None
    return shutil.which("chromium") or shutil.which("chromium-browser")


def overflow_check(html_dir: Path, chromium: str) -> dict[str, list[str]]:
    """:func:`overflowing_blocks` of every page, in a Chromium started for it."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        browser = launch(pw, chromium)
        try:
            return overflowing_blocks(html_dir, browser)
        finally:
            browser.close()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("html_dir", type=Path)
    ap.add_argument("--require-browser", action="store_true",
                    help=f"run the browser checks (overflow included) in {CHROMIUM}; fail if it is not installed")
    ap.add_argument("--screenshots", type=Path, default=Path("_build/screenshots"),
                    help="where the screenshots of the static explorers go (default: _build/screenshots)")
    args = ap.parse_args(argv)
    args.html_dir = args.html_dir.resolve()
    if not (args.html_dir / "index.html").is_file():
        print(f"check_offline_html: {args.html_dir} has no index.html (build the book first)", file=sys.stderr)
        return 1
    problems = external_resources(args.html_dir)
    found = {"links": link_text_problems(args.html_dir), "figures": uncaptioned_figures(args.html_dir),
             "latex": raw_latex_in_prose(args.html_dir)}
    chromium = find_chromium(args.require_browser)
    if chromium:
        problems += browser_check(args.html_dir, chromium)
        problems += static_explorers_check(args.html_dir, chromium, args.screenshots.resolve())
        found["overflow"] = overflow_check(args.html_dir, chromium)
    elif args.require_browser:
        problems.append(f"chromium is not installed at {CHROMIUM} (Debian package 'chromium'): the overflow "
                        "check cannot run")
    else:
        print("check_offline_html: chromium not installed, browser check skipped")
    found_problems, notes = readability_problems(found)
    problems += found_problems
    for note in notes:
        print(f"check_offline_html: pending (being rewritten): {note}")
    for p in problems:
        print(f"check_offline_html: {p}", file=sys.stderr)
    n_pages = len(list(args.html_dir.rglob("*.html")))
    print(f"check_offline_html: {n_pages} pages, {len(problems)} problems")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
