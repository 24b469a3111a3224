"""The live explorers: coalesced redraws (a burst of slider events draws once) and the escaped text line."""
import asyncio
import dataclasses

import matplotlib
import pytest

matplotlib.use("Agg")

from lagpair.control.heuristics import study_taus  # noqa: E402
from lagpair.widgets.redraw import Redraw  # noqa: E402


@pytest.fixture(scope="module")
def studies():
    return study_taus((0.3, 1.0), 64, 0)


def test_without_a_loop_every_event_draws_at_once():
    r = Redraw(lambda: None)
    for _ in range(3):
        r()
    assert (r.count, r.events) == (3, 3)


def test_a_burst_on_the_loop_draws_once_with_the_last_value():
    seen = []
    state = {"value": 0}

    async def burst():
        r = Redraw(lambda: seen.append(state["value"]), delay=0.05)
        for i in range(20):
            state["value"] = i
            r()
            await asyncio.sleep(0.001)
        assert r.count == 0  # nothing drawn while the keys are still coming
        await asyncio.sleep(0.2)
        return r

    r = asyncio.run(burst())
    assert (r.count, r.events, seen) == (1, 20, [19])


def test_now_cancels_a_pending_draw():
    async def run():
        r = Redraw(lambda: None, delay=0.05)
        r()
        r.now()
        await asyncio.sleep(0.1)
        return r

    assert asyncio.run(run()).count == 1


def test_heuristics_text_keeps_R_tot(studies):
    from lagpair.widgets.heuristics import HeuristicsExplorer

    box = HeuristicsExplorer(studies, beta=0.2).widget()
    text = box.children[1]
    assert "(&lt;R_tot&gt; = " in text.value and "<R_tot>" not in text.value
    assert box.redraw.count == 1


def test_heuristics_burst_in_a_kernel_like_loop_draws_once(studies):
    from lagpair.widgets.heuristics import HeuristicsExplorer

    box = HeuristicsExplorer(studies, beta=0.2).widget()
    beta_slider = box.children[0].children[1]

    async def keys():
        for i in range(20):
            beta_slider.value = round(0.21 + 0.01 * i, 2)
            await asyncio.sleep(0.005)
        await asyncio.sleep(0.5)

    asyncio.run(keys())
    assert box.redraw.events == 20 and box.redraw.count == 2  # the first draw, then one for the burst
    assert "beta = 0.40" in box.children[1].value


def test_learning_explorer_new_tau_draws_once():
    from lagpair.study.config import StudyConfig
    from lagpair.study.protocol import run_study
    from lagpair.widgets.learning import learning_explorer

    st = {tau: run_study(StudyConfig(tau=tau, betas=(0.0, 0.3), episodes=40, seeds=2, validate=16, jobs=1))
          for tau in (0.3, 0.5)}
    box = learning_explorer(st)
    tau_w, beta_w = box.children[0].children
    beta_w.value = 1
    tau_w.value = 0.5
    assert box.redraw.count == 3 and beta_w.value == 1  # the same beta at the new tau


def test_learning_explorer_offers_the_observation_model():
    from lagpair.study.config import StudyConfig
    from lagpair.study.protocol import run_study
    from lagpair.widgets import learning as wl

    def study(tau, observation):
        return run_study(StudyConfig(tau=tau, betas=(0.0, 0.3), episodes=40, seeds=2, validate=16, jobs=1,
                                     observation=observation))

    sets = {"paper": {0.3: study(0.3, "paper"), 0.5: study(0.5, "paper")},
            "prev_action": {0.3: study(0.3, "prev_action")}}
    box = wl.learning_explorer(sets)
    obs_w, tau_w, beta_w = box.children[0].children
    assert obs_w.options == ("paper", "prev_action") and tau_w.options == (0.3, 0.5)
    tau_w.value = 0.5
    beta_w.value = 1
    obs_w.value = "prev_action"  # one draw; the tau follows the set (0.3 only), the beta index stays
    assert box.redraw.count == 4 and tau_w.options == (0.3,) and tau_w.disabled and beta_w.value == 1
    panel = box.children[1].outputs[0]["data"]["text/plain"]
    assert panel.endswith("with 3 Axes>")
    moved = sets["prev_action"][0.3]
    moved = dataclasses.replace(moved, config=moved.config.replace(tau=0.5))
    with pytest.raises(ValueError, match="^studies: must hold one observation model per set"):
        wl.learning_explorer({"x": {0.3: sets["paper"][0.3], 0.5: moved}})
