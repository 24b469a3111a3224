"""Check that the built HTML book works offline.

1. No page loads a script, stylesheet, image or font from the network (links a
   reader may click are fine): every ``src``/``href`` of ``<script>``, ``<link>``,
   ``<img>``, ``<source>``, ``<iframe>`` is relative or ``data:``.
2. In headless Chromium (Debian's ``chromium`` package, started with the
   network features off), a chapter with equations renders them with the local
   MathJax (``mjx-container`` elements appear) and shows its figures.

Usage: python tools/check_offline_html.py _build/html [--require-browser]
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


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("html_dir", type=Path)
    ap.add_argument("--require-browser", action="store_true", help="fail if chromium is not installed")
    args = ap.parse_args(argv)
    args.html_dir = args.html_dir.resolve()
    if not (args.html_dir / "index.html").is_file():
        print(f"check_offline_html: {args.html_dir} has no index.html (build the book first)", file=sys.stderr)
        return 1
    problems = external_resources(args.html_dir)
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium:
        problems += browser_check(args.html_dir, chromium)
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
