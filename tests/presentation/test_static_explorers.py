"""The kernel-free explorers (lagpair.plots.widgets.static): their data are the studies' numbers, their text is escaped,
their size stays within a chapter's budget, and bad input is one ValueError naming the parameter.

Measured sizes (HTML of one explorer, script included), asserted below:
chapter 4's grid, 8 taus x 151 betas of heuristics: 237 kB (bound 0.4 MB);
chapter 7 at the paper's shape, 6 taus x 12 betas, 100 runs: 628 kB (bound 1 MB).
The hover values (<title> of every point and curve) are read from the SVG that static.js draws, run under Node.js
with a small DOM (skipped without node); tests/test_browser.py drives the same pages in chromium.
"""
import dataclasses
import json
import re

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")

from lagpair.study.config import BETAS as STUDY_BETAS  # noqa: E402
from lagpair.study.config import StudyConfig  # noqa: E402
from lagpair.control.heuristics import study_taus  # noqa: E402
from lagpair.plots.learning import running_mean  # noqa: E402
from lagpair.plots.pareto import code_label  # noqa: E402
from lagpair.study.protocol import run_study  # noqa: E402
from lagpair.extensions.observations import counter_rotation, observation_label, table_cells  # noqa: E402
from lagpair.plots.widgets import static  # noqa: E402
from lagpair.plots.widgets.heuristics import HeuristicsExplorer  # noqa: E402

CHAPTER4_TAUS = (0.01, 0.05, 0.1, 0.2, 0.3, 0.5, 0.7, 1.0)
TOL = 10.0 ** -static._DIGITS


@pytest.fixture(scope="module")
def heuristics():
    return study_taus((0.3, 1.0), 32, 0)


@pytest.fixture(scope="module")
def learned():
    return {tau: run_study(StudyConfig(tau=tau, betas=(0.0, 0.3, 0.6), episodes=600, seeds=2, validate=32, jobs=1))
            for tau in (0.3, 0.5)}


def _payload(explorer):
    """The JSON handed to the script in the HTML, parsed back."""
    text = re.search(r'mount\("lagpair-[0-9a-f]+", "\w+", (.*)\);</script>$', explorer._repr_html_()).group(1)
    return json.loads(text)


def test_heuristics_frames_are_the_studies_numbers(heuristics):
    ex = static.static_heuristics_explorer(heuristics)
    d = ex.data
    assert _payload(ex) == json.loads(json.dumps(d))  # what the page gets is what the tests read
    assert d["taus"] == [0.3, 1.0] and d["betas"] == list(static.BETAS) and len(d["betas"]) == 151
    live = HeuristicsExplorer(heuristics)
    for tau, f in zip(d["taus"], d["frames"]):
        st = heuristics[tau]
        np.testing.assert_allclose(f["R_E"], st.R_E, atol=TOL)
        np.testing.assert_allclose(f["R_lambda"], st.R_lambda, atol=TOL)
        assert sorted(f["front"]) == st.front.tolist() and f["supported"] == st.supported.tolist()
        for b, beta in enumerate(d["betas"]):
            mean, se = st.R_tot(beta)
            best = st.best(beta)
            assert f["best"][b] == best
            assert abs(f["mean"][b] - mean[best]) <= TOL and abs(f["stderr"][b] - se[best]) <= TOL
            assert f["text"][b] == live.describe(tau, beta)
            assert f["envelope"][b] == pytest.approx(mean[best], abs=TOL)
    assert d["codes"] == [code_label(c) for c in heuristics[0.3].codes]
    assert d["start"] == [0, 30]  # tau 0.3, beta 0.30


def test_the_text_is_escaped_in_the_html_and_in_the_json(heuristics):
    page = static.static_heuristics_explorer(heuristics)._repr_html_()
    markup, script, call = page.split("<script>")
    assert "<R_tot>" not in markup and "(&lt;R_tot&gt; = " in markup  # the first line, before the script runs
    payload = call.split(", ", 2)[2]
    assert "<" not in payload.removesuffix(");</script>") and "\\u003cR_tot\\u003e" in payload
    assert static._json({"s": "</script><b>"}) == '{"s":"\\u003c/script\\u003e\\u003cb\\u003e"}'
    assert "innerHTML" not in static._script()  # the script sets text only through textContent


def test_learning_frames_are_the_studies_numbers(learned):
    ex = static.static_learning_explorer(learned)
    d = ex.data
    assert _payload(ex) == json.loads(json.dumps(d))
    assert len(d["sets"]) == 1 and d["start"] == [0, 0, 1]
    (one_set,) = d["sets"]
    assert one_set["label"] == one_set["observation"] == "paper" and len(one_set["cells"]) == 16
    assert one_set["taus"] == [0.3, 0.5]
    for tau, f in zip(one_set["taus"], one_set["frames"]):
        st = learned[tau]
        np.testing.assert_allclose(np.array(f["heuristics"])[:, ::-1], st.test.heuristic_mean, atol=TOL)
        np.testing.assert_allclose(np.array(f["learned"])[:, ::-1], st.test.mean.reshape(-1, 2), atol=TOL)
        for b, p in enumerate(f["betas"]):
            best = st.best(b)
            assert p["beta"] == st.betas[b] and p["run"] == best["run"] and p["policy"] == best["policy"]
            assert p["counter"] == counter_rotation(best["policy"]).tolist()
            np.testing.assert_allclose(p["point"], [best["R_E"], best["R_lambda"], best["R_E_stderr"],
                                                    best["R_lambda_stderr"]], atol=TOL)
            assert abs(p["R_tot"] - best["R_tot"]) <= TOL
            curve = st.curves[b].astype(float)
            w = max(1, round(1500 / st.curve_bin))
            full = running_mean(curve[:, 0], w)
            assert p["curve"]["mean"][0] == pytest.approx(full[0], abs=TOL)
            assert p["curve"]["mean"][-1] == pytest.approx(full[-1], abs=TOL)
            assert len(p["curve"]["x"]) == min(static.CURVE_POINTS, full.size)
            assert f"<R_tot> = {best['R_tot']:.4f} +- {best['R_tot_stderr']:.4f}" in p["text"]
    one = static.static_learning_explorer(learned[0.5])  # one Study: a grid of one tau
    assert one.data["sets"][0]["taus"] == [0.5]


def test_sizes_within_a_chapter_budget(learned):
    """Chapter 4's grid (8 taus x 151 betas) and chapter 7's (6 taus x 12 betas at the paper's 100 runs)."""
    grid = study_taus(CHAPTER4_TAUS, 4, 0)  # the size does not depend on the number of flows
    h = static.static_heuristics_explorer(grid)
    assert len(h.data["frames"]) == 8 and 150_000 < h.nbytes < 400_000, h.nbytes
    small = run_study(StudyConfig(betas=STUDY_BETAS, episodes=200, seeds=2, validate=16, jobs=1))
    # the paper's shape: 100 runs of 50,000 episodes in 500 bins (values repeated: only the size is measured)
    paper = dataclasses.replace(small, config=small.config.replace(episodes=50_000, seeds=100), curve_bin=100,
                                test=dataclasses.replace(small.test, mean=np.tile(small.test.mean, (50, 1, 1)),
                                                         R_tot_stderr=np.tile(small.test.R_tot_stderr, (50, 1))),
                                curves=np.tile(small.curves, (1, 500, 1)))
    six = {tau: dataclasses.replace(paper, config=paper.config.replace(tau=tau))
           for tau in (0.1, 0.2, 0.3, 0.5, 0.7, 1.0)}
    lx = static.static_learning_explorer(six)
    frames = lx.data["sets"][0]["frames"]
    assert all(len(p["curve"]["x"]) == static.CURVE_POINTS for f in frames for p in f["betas"])
    assert len(frames[0]["learned"]) == 1200 and 200_000 < lx.nbytes < 1_000_000, lx.nbytes
    print(f"heuristics 8 x 151: {h.nbytes:,} bytes; learning 6 x 12 x 100 runs: {lx.nbytes:,} bytes")


def test_bad_input_is_one_value_error_naming_the_parameter(heuristics, learned):
    for bad in ({}, [1, 2], {0.3: "x"}, None):
        with pytest.raises(ValueError, match="^studies: "):
            static.static_heuristics_explorer(bad)
        with pytest.raises(ValueError, match="^studies: "):
            static.static_learning_explorer(bad)
    with pytest.raises(ValueError, match="^studies: .*key 0.5 holds tau = 0.3"):
        static.static_heuristics_explorer({0.5: heuristics[0.3]})
    with pytest.raises(ValueError, match="^studies: "):
        static.static_learning_explorer({0.3: heuristics[0.3]})
    for betas in ([0.3], [0.5, 0.1], [0.0, 2.0], [0.0, float("nan")], "ab", [[0.0, 0.1]]):
        with pytest.raises(ValueError, match=r"^betas: must be at least 2 increasing numbers in \[0, 1.5\]"):
            static.static_heuristics_explorer(heuristics, betas=betas)


# ---------------------------------------------------------------------------
# hover values: a <title> on every point and curve, with the studies' numbers
# ---------------------------------------------------------------------------

import shutil  # noqa: E402
import subprocess  # noqa: E402

NODE = shutil.which("node")

# A DOM of the few calls static.js makes (createElementNS, setAttribute, appendChild, textContent, querySelector,
# addEventListener), enough to run the real script under Node.js and read the SVG it draws.  After mounting, and
# after each slider move of MOVES, it prints every element of the plotting areas with its <title> text.
_HARNESS = r"""
const fs = require("fs");
function Node(tag) { this.tagName = tag; this.children = []; this.attrs = {}; this.style = {}; this._text = "";
                     this.listeners = {}; }
Node.prototype.setAttribute = function (k, v) { this.attrs[k] = String(v); };
Node.prototype.appendChild = function (c) { this.children.push(c); return c; };
Node.prototype.removeChild = function (c) { this.children.splice(this.children.indexOf(c), 1); return c; };
Object.defineProperty(Node.prototype, "firstChild", {get() { return this.children[0] || null; }});
Object.defineProperty(Node.prototype, "textContent", {
  get() { return this._text + this.children.map(c => c.textContent).join(""); },
  set(v) { this._text = String(v); this.children = []; }});
Node.prototype.addEventListener = function (type, f) { (this.listeners[type] = this.listeners[type] || []).push(f); };
function classes(n) { return ((n.attrs["class"] || "") + " " + (n.className || "")).split(" "); }
function find(n, test, out) {
  n.children.forEach(c => { if (test(c)) out.push(c); find(c, test, out); });
  return out;
}
Node.prototype.querySelector = function (sel) { return find(this, c => classes(c).includes(sel.slice(1)), [])[0]; };
const [input, script] = [process.argv[2], process.argv[3]];
const {uid, kind, data, moves, table} = JSON.parse(fs.readFileSync(input, "utf8"));
const root = new Node("div");
["lp-controls", "lp-text", "lp-figure"].forEach(c => { const n = new Node("div"); n.attrs["class"] = c;
                                                      root.appendChild(n); });
global.window = global;
global.document = {createElementNS: (ns, tag) => new Node(tag), createElement: tag => new Node(tag),
                   createTextNode: s => { const n = new Node("#text"); n._text = s; return n; },
                   querySelectorAll: () => [root]};
eval(fs.readFileSync(script, "utf8"));
window.lagpairStatic.mount(uid, kind, data);
function snapshot() {
  if (table) {  // the policy table's cells [x, y, width, title] and the text line
    const cells = find(root, c => classes(c).includes("lp-state"), []);
    return {text: root.querySelector(".lp-text").textContent,
            cells: cells.map(c => [+c.attrs.x, +c.attrs.y, +c.attrs.width,
                                   c.children.find(t => t.tagName === "title")._text])};
  }
  const areas = find(root, c => c.tagName === "g" && c.attrs["clip-path"], []);
  return areas.map(g => g.children.filter(c => c.tagName !== "text").map(c => {
    const title = c.children.find(t => t.tagName === "title");
    return [c.tagName, c.attrs["class"] || "", title === undefined ? null : title._text];
  }));
}
const shots = [snapshot()];
moves.forEach(([name, value]) => {
  const slider = find(root, c => classes(c).includes("lp-" + name), [])[0];
  slider.value = value;
  slider.listeners.input.forEach(f => f());
  shots.push(snapshot());
});
process.stdout.write(JSON.stringify(shots));
"""

NUMBER = r"(-?\d+\.\d{4})"
VALUES = re.compile(rf"<R_lambda> = {NUMBER} \+- {NUMBER}, <R_E> = {NUMBER} \+- {NUMBER}; "
                    rf"<R_tot>\(beta = ([\d.]+)\) = {NUMBER} \+- {NUMBER}$")


def _hover(explorer, tmp_path, moves=(), table=False):
    """The plotting areas' elements [tag, class, title] after mounting and after each slider move (``table``:
    instead the policy table's cells [x, y, width, title] and the text line)."""
    if NODE is None:
        pytest.skip("Node.js is not installed: the hover values are checked by running static.js under node")
    page = explorer._repr_html_()
    uid, kind = re.search(r'mount\("(lagpair-[0-9a-f]+)", "(\w+)"', page).groups()
    (tmp_path / "in.json").write_text(json.dumps({"uid": uid, "kind": kind, "data": _payload(explorer),
                                                  "moves": [list(m) for m in moves], "table": table}))
    (tmp_path / "harness.js").write_text(_HARNESS)
    script = tmp_path / "static.js"
    script.write_text(static._script())
    out = subprocess.run([NODE, str(tmp_path / "harness.js"), str(tmp_path / "in.json"), str(script)],
                         capture_output=True, text=True, timeout=60, check=True)
    return json.loads(out.stdout)


def _close(text_value, want):
    assert abs(float(text_value) - want) <= 6e-5, (text_value, want)


def _check_values(title, R_lambda, se_lambda, R_E, se_E, beta, R_tot, se_tot):
    match = VALUES.search(title)
    assert match, title
    got = match.groups()
    for value, want in zip(got[:4], (R_lambda, se_lambda, R_E, se_E)):
        _close(value, want)
    assert float(got[4]) == pytest.approx(beta)
    _close(got[5], R_tot)
    _close(got[6], se_tot)


def test_stderr_parts_give_every_heuristic_stderr_at_every_beta(heuristics, learned):
    # the three numbers per heuristic the script combines are the studies' standard errors at any beta
    ex = static.static_heuristics_explorer(heuristics)
    for tau, f in zip(ex.data["taus"], ex.data["frames"]):
        a, c, rho = (np.array(f[k]) for k in ("se_lambda", "se_E", "rho"))
        for beta in (0.0, 0.3, 0.77, 1.5):
            _, se = heuristics[tau].R_tot(beta)
            np.testing.assert_allclose(np.sqrt(a**2 + 2 * beta * rho * a * c + beta**2 * c**2), se, atol=5e-6)
    lx = static.static_learning_explorer(learned)
    for tau, f in zip(lx.data["sets"][0]["taus"], lx.data["sets"][0]["frames"]):
        parts = f["heuristics_stderr"]
        a, c, rho = (np.array(parts[k]) for k in ("se_lambda", "se_E", "rho"))
        for beta in (0.0, 0.6):
            _, se = learned[tau].heuristic_R_tot(beta)
            np.testing.assert_allclose(np.sqrt(a**2 + 2 * beta * rho * a * c + beta**2 * c**2), se, atol=5e-6)
        np.testing.assert_allclose(f["learned_stderr"], learned[tau].test.R_tot_stderr.reshape(-1), atol=TOL)
    assert lx.data["codes"] == [code_label(c) for c in heuristics[0.3].codes]


def test_heuristics_explorer_hover_values(heuristics, tmp_path):
    ex = static.static_heuristics_explorer(heuristics)
    start, moved, other_tau = _hover(ex, tmp_path, moves=[("beta", 100), ("tau", 1)])
    for shot, (tau, beta) in ((start, (0.3, 0.3)), (moved, (0.3, 1.0)), (other_tau, (1.0, 1.0))):
        st = heuristics[tau]
        plane, lines = shot
        # every point and every curve of both panels has its values
        assert all(title for _, _, title in plane + lines), [e for e in plane + lines if not e[2]]
        mean, se = st.R_tot(beta)
        best = st.best(beta)
        triangles = [title for tag, _, title in plane if title.startswith(("heuristic", "naive", "passive"))]
        assert len(triangles) == 81 + 2  # the 81 markers, and the naive and passive markers on top
        for i in range(81):
            title = triangles[i]
            assert f"heuristic {code_label(st.codes[i])} (tau = {tau:g}): " in title
            _check_values(title, st.R_lambda[i], st.R_lambda_stderr[i], st.R_E[i], st.R_E_stderr[i], beta,
                          mean[i], se[i])
        assert triangles[81].startswith(f"naive, heuristic {code_label(st.codes[st.naive_index])}")
        assert triangles[82].startswith(f"passive, heuristic {code_label(st.codes[st.passive_index])}")
        star = [title for _, cls, title in plane if cls == "lp-best"]
        assert len(star) == 1 and star[0].startswith(f"best heuristic at beta = {beta:.2f}: ")
        assert f"heuristic {code_label(st.codes[best])} (tau = {tau:g}): " in star[0]
        _check_values(star[0], st.R_lambda[best], st.R_lambda_stderr[best], st.R_E[best], st.R_E_stderr[best], beta,
                      mean[best], se[best])
        front = [title for _, _, title in plane if title.startswith("on the front: ")]
        assert len(front) == len(st.front)
        iso = [title for _, cls, title in plane if cls == "lp-iso"][0]
        assert f"constant <R_tot> = {mean[best]:.4f} +- {se[best]:.4f} at beta = {beta:.2f}" in iso
        # the lines panel: one line per heuristic with its <R_tot> at this beta, the envelope, the beta marker
        per_line = [title for tag, _, title in lines if tag == "polyline" and "<R_tot> = " in title
                    and title.startswith(("heuristic", "naive", "passive"))]
        assert len(per_line) == 83
        for i in range(81):
            assert f"heuristic {code_label(st.codes[i])} (tau = {tau:g}): <R_tot> = " in per_line[i]
            at_beta = re.search(rf"at beta = {beta:.2f}: {NUMBER} \+- {NUMBER}$", per_line[i])
            _close(at_beta.group(1), mean[i])
            _close(at_beta.group(2), se[i])
        envelope = [title for _, _, title in lines if title.startswith("best heuristic at each beta")][0]
        assert envelope.endswith(f"{code_label(st.codes[best])}, <R_tot> = {mean[best]:.4f} +- {se[best]:.4f}")


def test_learning_explorer_hover_values(learned, tmp_path):
    ex = static.static_learning_explorer(learned)
    start, moved = _hover(ex, tmp_path, moves=[("beta", 2)])
    st = learned[0.3]
    B = st.betas.size
    for shot, b in ((start, 1), (moved, 2)):
        beta = st.betas[b]
        plane, curve = shot
        assert all(title for _, _, title in plane + curve), [e for e in plane + curve if not e[2]]
        heur = [title for _, _, title in plane if title.startswith("heuristic ")]
        mean, se = st.heuristic_R_tot(beta)
        assert len(heur) == 81
        for i in (0, 26, 80):
            assert heur[i].startswith(f"heuristic {code_label(st.heuristic_codes[i])} (tau = 0.3): ")
            _check_values(heur[i], st.test.heuristic_mean[i, 0], st.test.heuristic_stderr[i, 0],
                          st.test.heuristic_mean[i, 1], st.test.heuristic_stderr[i, 1], beta, mean[i], se[i])
        points = [title for _, _, title in plane if title.startswith("learned, run ")]
        assert len(points) == st.seeds * B
        for k in range(st.seeds):
            for bb in range(B):
                title = points[k * B + bb]
                assert title.startswith(f"learned, run {k}, beta = {st.betas[bb]:g} (tau = 0.3): ")
                got = re.search(rf"<R_lambda> = {NUMBER}, <R_E> = {NUMBER}; <R_tot>\(beta = [\d.]+\) = {NUMBER} "
                                rf"\+- {NUMBER}$", title).groups()
                for value, want in zip(got, (*st.test.mean[k, bb], st.test.R_tot[k, bb], st.test.R_tot_stderr[k, bb])):
                    _close(value, want)
        best = st.best(b)
        marker = [title for _, cls, title in plane if cls == "lp-best"][0]
        assert marker.startswith(f"best learned policy at beta = {beta:g}, run {best['run']} (tau = 0.3): ")
        assert marker.endswith(f"<R_tot> = {best['R_tot']:.4f} +- {best['R_tot_stderr']:.4f}")
        assert f"<R_lambda> = {best['R_lambda']:.4f} +- {best['R_lambda_stderr']:.4f}" in marker
        line = [title for _, cls, title in curve if cls == "lp-curve"][0]
        assert line.startswith(f"learning curve, run {best['run']}, beta = {beta:g} (tau = 0.3): running average")


@pytest.fixture(scope="module")
def observed(learned):
    """Two sets: the paper's studies at tau 0.3 and 0.5, and the "fine" observation at tau 0.3 only."""
    fine = run_study(StudyConfig(tau=0.3, betas=(0.0, 0.3), episodes=600, seeds=2, validate=32, jobs=1,
                                 observation="fine"))
    return {"paper": learned, "fine (8 x 8)": {0.3: fine}}


def test_observation_sets_are_their_studies_numbers(observed):
    ex = static.static_learning_explorer(observed)
    d = ex.data
    assert _payload(ex) == json.loads(json.dumps(d))
    assert [q["label"] for q in d["sets"]] == ["paper", "fine (8 x 8)"]
    assert [q["observation"] for q in d["sets"]] == ["paper", "fine"]
    assert ex.first_text.startswith("paper: tau = 0.3, beta = 0.3: best learned policy")
    fine, study = d["sets"][1], observed["fine (8 x 8)"][0.3]
    assert fine["taus"] == [0.3] and fine["cells"] == table_cells("fine").tolist()
    assert fine["states"] == [observation_label("fine", s) for s in range(64)]
    for b, p in enumerate(fine["frames"][0]["betas"]):
        best = study.best(b)
        assert len(p["policy"]) == 64 and p["policy"] == best["policy"]
        assert p["counter"] == counter_rotation(best["policy"], "fine").tolist()
        assert p["text"].startswith(f"fine (8 x 8): tau = 0.3, beta = {study.betas[b]:g}: best learned")


def test_the_observation_slider_draws_the_richer_table(observed, tmp_path):
    # start at the paper's tau = 0.5, beta index 1; the fine set has tau = 0.3 only: the tau slider follows
    ex = static.static_learning_explorer(observed)
    start, paper_05, fine, back = _hover(ex, tmp_path, moves=[("tau", 1), ("observation", 1), ("observation", 0)],
                                         table=True)
    for shot, label, tau, study, obs in ((start, "paper", 0.3, observed["paper"][0.3], "paper"),
                                         (paper_05, "paper", 0.5, observed["paper"][0.5], "paper"),
                                         (fine, "fine (8 x 8)", 0.3, observed["fine (8 x 8)"][0.3], "fine"),
                                         (back, "paper", 0.3, observed["paper"][0.3], "paper")):
        best = study.best(1)
        assert shot["text"].startswith(f"{label}: tau = {tau:g}, beta = 0.3: best learned policy of run {best['run']}")
        cells = shot["cells"]
        assert len(cells) == len(best["policy"]) == len(table_cells(obs))
        assert [title for *_, title in cells] == [f"state {s}: {observation_label(obs, s)}; action {a}"
                                                  for s, a in enumerate(best["policy"])]
        # the drawn cells are table_cells scaled to the 240-pixel table at (100, 50)
        np.testing.assert_allclose([c[:3] for c in cells],
                                   [[100 + 60 * x, 50 + 60 * y, 60 * w] for x, y, w in table_cells(obs)])


def test_sets_bad_input_is_one_value_error(observed):
    mixed = {0.3: observed["paper"][0.3], 0.5: observed["fine (8 x 8)"][0.3]}
    with pytest.raises(ValueError, match="^studies: must map each tau"):
        static.static_learning_explorer(mixed)
    fine = observed["fine (8 x 8)"][0.3]
    relabelled = dataclasses.replace(fine, config=fine.config.replace(tau=0.5))
    with pytest.raises(ValueError, match=r"^studies: must hold one observation model per set \(set 'x' mixes fine, "
                                         r"paper\)"):
        static.static_learning_explorer({"x": {0.3: observed["paper"][0.3], 0.5: relabelled}})
    with pytest.raises(ValueError, match="^studies: "):
        static.static_learning_explorer({"x": {}})
