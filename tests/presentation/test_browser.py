"""The explorers in a real browser: Debian's chromium driven by Playwright.

Static: standalone pages of the kernel-free explorers, opened with every
network request aborted; each slider moves the text and the figure; two
screenshots per explorer go to _build/screenshots/.  Live: JupyterLab on
localhost runs a generated notebook holding the heuristics explorer; moving
each slider by keyboard changes the text (which keeps "<R_tot>") and the
figure, and a burst of 20 key presses draws fewer times than the kernel
receives value changes of it (each drew before the coalescing), at least once
after them, with the final value: the text, the slider's readout and the
kernel's slider agree.  How many changes the front end merges, and so how many
draws the burst takes, depends on the timing of the browser and the kernel:
the test does not bound it (the coalescing itself is tested on a fake clock in
test_widget_redraw.py).  The same
test with the text escape removed (the notebook replaces
``lagpair.plots.widgets.heuristics._as_html`` by the identity) must fail: it is an
expected failure, strict.

Without /usr/bin/chromium the tests are skipped, unless the environment
variable CI is set: then they fail.
"""
import importlib.util
import json
import os
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
CHROMIUM = Path("/usr/bin/chromium")
SHOTS = ROOT / "_build" / "screenshots"

pytestmark = pytest.mark.browser

spec = importlib.util.spec_from_file_location("check_offline_html", ROOT / "tools" / "check_offline_html.py")
check = importlib.util.module_from_spec(spec)
spec.loader.exec_module(check)


@pytest.fixture(scope="module")
def browser():
    if not CHROMIUM.exists():
        if os.environ.get("CI"):
            pytest.fail(f"{CHROMIUM} is missing (Debian package 'chromium'); CI must run the browser tests")
        pytest.skip(f"{CHROMIUM} is missing (Debian package 'chromium'): browser tests skipped")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=str(CHROMIUM))
        yield b
        b.close()


# ---------------------------------------------------------------------------
# static explorers, offline
# ---------------------------------------------------------------------------

@pytest.fixture(scope="module")
def static_pages(tmp_path_factory):
    import matplotlib

    matplotlib.use("Agg")
    from lagpair.study.config import StudyConfig
    from lagpair.control.heuristics import study_taus
    from lagpair.study.protocol import run_study
    from lagpair.plots.widgets.static import static_heuristics_explorer, static_learning_explorer

    out = tmp_path_factory.mktemp("static")
    learned = {tau: run_study(StudyConfig(tau=tau, betas=(0.0, 0.3, 0.6), episodes=2000, seeds=2, validate=32,
                                          jobs=1)) for tau in (0.3, 0.5)}
    pages = {"heuristics": static_heuristics_explorer(study_taus((0.3, 1.0), 32, 0)),
             "learning": static_learning_explorer(learned)}
    for kind, ex in pages.items():
        ex.save(out / f"{kind}.html")
    return out


@pytest.mark.parametrize("kind", ["heuristics", "learning"])
def test_static_explorer_moves_offline(browser, static_pages, kind):
    blocked = []
    page = check.offline_page(browser, blocked)
    try:
        page.goto((static_pages / f"{kind}.html").as_uri())
        root = page.locator(".lagpair-static")
        assert root.count() == 1
        problems, texts = check.exercise_explorer(root, SHOTS, f"static_{kind}")
        assert problems == [] and page.errors == [] and blocked == []
        assert len(texts) == 3 and len(set(texts)) == 3  # the start, after beta, after tau
        if kind == "heuristics":
            assert all("(<R_tot> = " in t for t in texts), texts  # shown literally, not read as a tag
            assert texts[1].startswith("tau = 0.3, beta = 0.42:") and texts[2].startswith("tau = 1, beta = 0.42:")
        else:
            assert texts[1].startswith("tau = 0.3, beta = 0.6:") and texts[2].startswith("tau = 0.5, beta = 0.6:")
        for n in (1, 2):
            assert (SHOTS / f"static_{kind}_{n}.png").stat().st_size > 10_000
    finally:
        page.context.close()


def test_a_page_asking_the_network_is_caught(browser, tmp_path):
    (tmp_path / "p.html").write_text('<html><body><img src="https://example.org/x.png"></body></html>')
    blocked = []
    page = check.offline_page(browser, blocked)
    page.goto((tmp_path / "p.html").as_uri())
    page.context.close()
    assert blocked == ["https://example.org/x.png"]


def test_the_book_check_moves_every_static_explorer(browser, static_pages, tmp_path):
    """tools/check_offline_html.py on a built-like site: both explorers moved, screenshots written; an explorer
    whose script never runs is a problem line."""
    site = tmp_path / "html"
    site.mkdir()
    (site / "index.html").write_text("<html><body>index</body></html>")
    body = "".join((static_pages / f"{k}.html").read_text() for k in ("heuristics", "learning"))
    (site / "07_page.html").write_text(body)
    broken = (static_pages / "heuristics.html").read_text().replace("window.lagpairStatic.mount(", "void (")
    (site / "08_broken.html").write_text(broken)
    shots = tmp_path / "shots"
    problems = check.static_explorers_check(site, str(CHROMIUM), shots, browser)
    assert problems == ["08_broken.html: 08_broken_heuristics0: the explorer drew nothing"], problems
    assert sorted(p.name for p in shots.iterdir()) == ["07_page_heuristics0_1.png", "07_page_heuristics0_2.png",
                                                      "07_page_learning1_1.png", "07_page_learning1_2.png"]


@pytest.mark.browser
def test_static_explorers_work_in_a_built_jupyter_book(browser, tmp_path):
    """A one-page Jupyter Book with the book's configuration (theme, offline extension) and a notebook showing
    both explorers: its inline scripts run in the built HTML and the sliders move, offline."""
    import shutil

    shutil.copy(ROOT / "_config.yml", tmp_path / "_config.yml")
    shutil.copytree(ROOT / "book" / "_ext", tmp_path / "book" / "_ext")
    shutil.copy(ROOT / "book" / "references.bib", tmp_path / "book" / "references.bib")  # _config.yml names it
    (tmp_path / "_toc.yml").write_text("format: jb-book\nroot: explorers\n")
    code = ["from lagpair.study.config import StudyConfig\nfrom lagpair.control.heuristics import study_taus\n"
            "from lagpair.study.protocol import run_study\n"
            "from lagpair.plots.widgets.static import static_heuristics_explorer, static_learning_explorer\n"
            "static_heuristics_explorer(study_taus((0.3, 1.0), 8, 0))",
            "static_learning_explorer({t: run_study(StudyConfig(tau=t, betas=(0.0, 0.3), episodes=1000, seeds=2, "
            "validate=16, jobs=1)) for t in (0.3, 0.5)})"]
    cells = [{"cell_type": "markdown", "metadata": {}, "source": "# Explorers"}] + [
        {"cell_type": "code", "metadata": {}, "outputs": [], "execution_count": None, "source": c} for c in code]
    (tmp_path / "explorers.ipynb").write_text(json.dumps({
        "nbformat": 4, "nbformat_minor": 5, "cells": cells,
        "metadata": {"kernelspec": {"name": "python3", "display_name": "Python 3", "language": "python"}}}))
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    build = subprocess.run([str(Path(sys.executable).with_name("jupyter-book")), "build", ".", "-W", "-n",
                            "--keep-going"], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert build.returncode == 0, build.stdout[-1500:] + build.stderr[-1500:]
    html_dir = tmp_path / "_build" / "html"
    assert (html_dir / "explorers.html").read_text().count('class="lagpair-static"') == 2
    problems = check.static_explorers_check(html_dir, str(CHROMIUM), SHOTS / "jupyter_book", browser)
    assert problems == [], problems
    assert len(list((SHOTS / "jupyter_book").glob("explorers_*.png"))) == 4


# ---------------------------------------------------------------------------
# the live heuristics explorer in JupyterLab
# ---------------------------------------------------------------------------

def _notebook(escape: bool) -> dict:
    first = ["import matplotlib\n", "from lagpair.control.heuristics import study_taus\n",
             "import lagpair.plots.widgets.heuristics as wh\n"]
    if not escape:
        first.append("wh._as_html = lambda text: text  # the defect: the text line unescaped\n")
    first += ["box = wh.HeuristicsExplorer(study_taus((0.3, 1.0), 16, 0), beta=0.3).widget()\n", "box"]
    cell = {"cell_type": "code", "metadata": {}, "outputs": [], "execution_count": None}
    return {"nbformat": 4, "nbformat_minor": 5,
            "metadata": {"kernelspec": {"name": "python3", "display_name": "Python 3", "language": "python"}},
            "cells": [{**cell, "id": "explorer", "source": first},
                      {**cell, "id": "count", "source": ['print(f"DRAWS {box.redraw.count} EVENTS '
                                                         '{box.redraw.events} BETA '
                                                         '{box.children[0].children[1].value:.2f}")']}]}


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def lab():
    """JupyterLab on 127.0.0.1 (no token, no network), root a temp dir with the two notebooks; always stopped."""
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for escape in (True, False):
            (tmp / f"explorer_{'escaped' if escape else 'raw'}.ipynb").write_text(json.dumps(_notebook(escape)))
        port = _free_port()
        env = {**os.environ, "PYTHONPATH": str(ROOT), "JUPYTER_CONFIG_DIR": str(tmp / ".config"),
               "JUPYTER_RUNTIME_DIR": str(tmp / ".runtime"), "MPLBACKEND": "module://matplotlib_inline.backend_inline"}
        cmd = [sys.executable, "-m", "jupyterlab", "--no-browser", "--ServerApp.token=", "--ServerApp.password=",
               "--ServerApp.ip=127.0.0.1", f"--ServerApp.port={port}", "--ServerApp.port_retries=0",
               f"--ServerApp.root_dir={tmp}", f"--LabApp.user_settings_dir={tmp / '.settings'}",
               f"--LabApp.workspaces_dir={tmp / '.workspaces'}", "--LabApp.news_url=",
               "--LabApp.check_for_updates_class=jupyterlab.NeverCheckForUpdate", "--LabApp.extension_manager=readonly"]
        if os.geteuid() == 0:  # containers run as root; the server is bound to 127.0.0.1 and lives for this test
            cmd.append("--allow-root")
        with open(tmp / "lab.log", "w") as log:
            server = subprocess.Popen(cmd, env=env, cwd=tmp, stdout=subprocess.DEVNULL, stderr=log)
        try:
            url = f"http://127.0.0.1:{port}"
            for _ in range(120):
                try:
                    urllib.request.urlopen(f"{url}/api/status", timeout=1)
                    break
                except OSError:
                    if server.poll() is not None:
                        pytest.fail(f"jupyter lab exited: {(tmp / 'lab.log').read_text()[-800:]}")
                    time.sleep(0.25)
            else:
                pytest.fail("jupyter lab did not answer within 30 s")
            yield url
        finally:
            server.terminate()
            try:
                server.wait(10)
            except subprocess.TimeoutExpired:
                server.kill()
                server.wait()


def _run_cell(page, index):
    """Run cell ``index``; press again if the kernel was not ready to take it (its prompt stays "[ ]:")."""
    cell = page.locator(".jp-Notebook .jp-Cell").nth(index)
    prompt = cell.locator(".jp-InputPrompt")
    before = prompt.inner_text()
    for _ in range(10):
        cell.locator(".jp-InputArea-editor").click()
        page.keyboard.press("Shift+Enter")
        for _ in range(20):
            now = prompt.inner_text()
            if now != before and now.strip() not in ("[ ]:", ""):
                return
            page.wait_for_timeout(100)
    raise AssertionError(f"cell {index} did not run: its prompt stays {before!r}")


#: shut down every session (and its kernel) from the page, with the server's XSRF cookie
_CLOSE_SESSIONS = """async () => {
  const xsrf = (document.cookie.match(/_xsrf=([^;]+)/) || [])[1] || "";
  const sessions = await (await fetch("/api/sessions")).json();
  for (const s of sessions) await fetch("/api/sessions/" + s.id, {method: "DELETE", headers: {"X-XSRFToken": xsrf}});
  return sessions.length;
}"""


def _state(out):
    return out.locator(".widget-html-content").inner_text(), out.locator(".widget-output img").get_attribute("src")


def _wait_change(page, out, old, timeout=20.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        new = _state(out)
        if new[0] != old[0] and new[1] != old[1]:
            page.wait_for_timeout(600)  # let a last coalesced draw land
            return _state(out)
        page.wait_for_timeout(100)
    raise AssertionError(f"the explorer did not change within {timeout:g} s: {new[0]!r}")


def _counts(page):
    """The kernel's draws and events so far, and its beta slider's value (as the text line writes it)."""
    _run_cell(page, 1)
    line = page.locator(".jp-Cell").nth(1).locator(".jp-OutputArea-output", has_text="DRAWS")
    line.wait_for(timeout=20_000)
    _, draws, _, events, _, beta = line.inner_text().split()
    return int(draws), int(events), beta


@pytest.mark.browser
@pytest.mark.parametrize("escape", [True, pytest.param(False, marks=pytest.mark.xfail(
    strict=True, raises=AssertionError, reason="without the escape the HTML widget reads <R_tot> as a tag and drops it"))])
def test_live_explorer_in_jupyterlab(browser, lab, escape):
    from playwright.sync_api import expect

    (SHOTS / f"live_failed_{'escaped' if escape else 'raw'}.png").unlink(missing_ok=True)
    context = browser.new_context(viewport={"width": 1400, "height": 1000})
    context.route("**/*", lambda r: r.continue_() if r.request.url.startswith(lab) else r.abort())
    page = context.new_page()
    try:
        name = f"explorer_{'escaped' if escape else 'raw'}"
        page.goto(f"{lab}/lab/workspaces/{name}/tree/{name}.ipynb?reset")  # its own workspace: one notebook open
        page.locator(".jp-Notebook .jp-Cell").first.wait_for(timeout=30_000)
        dialog = page.locator(".jp-Dialog")
        if dialog.count():  # a kernel-choice dialog: take the proposed kernel
            dialog.locator(".jp-mod-accept").click()
        page.locator(".jp-StatusBar-TextItem", has_text="| Idle").first.wait_for(timeout=30_000)  # kernel ready
        _run_cell(page, 0)
        out = page.locator(".jp-Cell").first.locator(".jp-Cell-outputArea")
        out.locator(".widget-output img").wait_for(timeout=30_000)
        state = _state(out)
        assert "tau = 0.3, beta = 0.30" in state[0]
        assert "(<R_tot> = " in state[0], state[0]
        sliders = out.locator(".noUi-handle")
        assert sliders.count() == 2
        # one key on each slider: the text and the figure change
        for i, key in ((1, "ArrowRight"), (0, "ArrowRight")):
            sliders.nth(i).focus()
            sliders.nth(i).press(key)
            state = _wait_change(page, out, state)
            assert "(<R_tot> = " in state[0], state[0]
        assert "tau = 1, beta = 0.31" in state[0]
        draws, events, beta = _counts(page)
        assert beta == "0.31"
        # a burst of 20 presses on beta: fewer draws than the kernel's events, the last with the final value
        sliders.nth(1).focus()
        for _ in range(20):
            sliders.nth(1).press("ArrowRight")
        readout = out.locator(".widget-readout").nth(1)
        expect(readout).to_have_text("0.51", timeout=20_000)  # the browser's slider took every press
        state = _wait_change(page, out, state)
        page.wait_for_function("() => document.querySelector('.widget-html-content')?.innerText"
                               ".includes('beta = 0.51')", timeout=20_000)
        page.wait_for_timeout(800)
        now_draws, now_events, beta = _counts(page)
        burst_draws, burst_events = now_draws - draws, now_events - events
        print(f"burst of 20 presses: the kernel saw {burst_events} events and drew {burst_draws} times")
        # ipywidgets' front end merges the changes made while a message is pending, so the kernel sees some
        # of the 20 presses (how many depends on the timing); without the coalescing each of those would draw
        assert 1 <= burst_draws < burst_events <= 20, (burst_draws, burst_events)
        text = _state(out)[0]
        assert beta == "0.51" and readout.inner_text().strip() == beta, (beta, readout.inner_text())  # the kernel too
        assert text.startswith(f"tau = 1, beta = {beta}:") and "(<R_tot> = " in text, text
        SHOTS.mkdir(parents=True, exist_ok=True)
        out.screenshot(path=str(SHOTS / f"live_heuristics_{'escaped' if escape else 'raw'}.png"))
    except Exception:
        SHOTS.mkdir(parents=True, exist_ok=True)  # what the browser showed, to read the failure
        page.screenshot(path=str(SHOTS / f"live_failed_{'escaped' if escape else 'raw'}.png"))
        raise
    finally:
        page.evaluate(_CLOSE_SESSIONS)  # the next notebook starts on a fresh kernel, this one is freed
        context.close()
