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
            own = pw.chromium.launch(executable_path=chromium)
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


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("html_dir", type=Path)
    ap.add_argument("--require-browser", action="store_true", help="fail if chromium is not installed")
    ap.add_argument("--screenshots", type=Path, default=Path("_build/screenshots"),
                    help="where the screenshots of the static explorers go (default: _build/screenshots)")
    args = ap.parse_args(argv)
    args.html_dir = args.html_dir.resolve()
    if not (args.html_dir / "index.html").is_file():
        print(f"check_offline_html: {args.html_dir} has no index.html (build the book first)", file=sys.stderr)
        return 1
    problems = external_resources(args.html_dir)
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium:
        problems += browser_check(args.html_dir, chromium)
        problems += static_explorers_check(args.html_dir, chromium, args.screenshots.resolve())
    elif args.require_browser:
        problems.append("chromium is not installed (Debian package 'chromium')")
    else:
        print("check_offline_html: chromium not installed, browser check skipped")
    for p in problems:
        print(f"check_offline_html: {p}", file=sys.stderr)
    n_pages = len(list(args.html_dir.rglob("*.html")))
    print(f"check_offline_html: {n_pages} pages, {len(problems)} problems")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
