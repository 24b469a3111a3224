"""The live explorers: coalesced redraws (a burst of slider events draws once) and the escaped text line.

The coalescing is tested on a fake loop whose clock the test advances by hand (no wall clock); the tests on
asyncio's loop send their events without yielding to it, so no timer can fire inside a burst however slow
the machine.
"""
import asyncio
import dataclasses
import heapq
import itertools

import matplotlib
import pytest
from hypothesis import given, settings
from hypothesis import strategies as hs

matplotlib.use("Agg")

from lagpair.control.heuristics import study_taus  # noqa: E402
from lagpair.plots.widgets.redraw import DELAY, Redraw  # noqa: E402


class FakeLoop:
    """The part of an asyncio loop Redraw uses (``call_later``), on a clock that moves only by :meth:`advance_to`."""

    class Handle:
        def __init__(self):
            self.cancelled = False

        def cancel(self):
            self.cancelled = True

    def __init__(self):
        self.time = 0.0
        self._timers = []  # (when, order, handle, callback)
        self._order = itertools.count()

    def call_later(self, delay, callback):
        handle = self.Handle()
        heapq.heappush(self._timers, (self.time + delay, next(self._order), handle, callback))
        return handle

    def pending(self):
        return sum(not h.cancelled for _, _, h, _ in self._timers)

    def advance_to(self, t):
        """Run the timers due by ``t`` in order, each at its own time; the clock ends at ``t``."""
        assert t >= self.time
        while self._timers and self._timers[0][0] <= t:
            when, _, handle, callback = heapq.heappop(self._timers)
            if not handle.cancelled:
                self.time = when
                callback()
        self.time = t


class Slider:
    """A value, a fake loop and a Redraw drawing (time, value) into ``drawn``."""

    def __init__(self, delay=DELAY):
        self.loop = FakeLoop()
        self.value = None
        self.drawn = []
        self.redraw = Redraw(lambda: self.drawn.append((self.loop.time, self.value)), delay,
                             get_loop=lambda: self.loop)

    def move(self, t, value):
        self.loop.advance_to(t)
        self.value = value
        self.redraw({"new": value})


def test_a_burst_within_the_delay_draws_once_with_the_latest_value():
    s = Slider(delay=0.15)
    for i in range(20):  # key repeat every 30 ms: each event comes before the previous one's timer
        s.move(0.03 * i, i)
    assert s.drawn == [] and s.loop.pending() == 1
    s.loop.advance_to(0.57 + 0.15 - 1e-9)
    assert s.drawn == []  # quiet for just under the delay: still waiting
    s.loop.advance_to(10.0)
    assert s.drawn == [(pytest.approx(0.57 + 0.15), 19)] and (s.redraw.count, s.redraw.events) == (1, 20)
    assert s.loop.pending() == 0


def test_events_further_apart_than_the_delay_draw_once_each():
    s = Slider(delay=0.15)
    for i in range(5):
        s.move(0.2 * i, i)
    s.loop.advance_to(10.0)
    assert [v for _, v in s.drawn] == [0, 1, 2, 3, 4] and (s.redraw.count, s.redraw.events) == (5, 5)
    assert [t for t, _ in s.drawn] == pytest.approx([0.15, 0.35, 0.55, 0.75, 0.95])


def test_now_cancels_a_pending_draw_on_the_fake_loop():
    s = Slider(delay=0.15)
    s.move(0.0, "a")
    s.move(0.1, "b")
    s.loop.advance_to(0.12)
    s.redraw.now()  # e.g. the first draw of a cell, or a control that must show at once
    assert s.drawn == [(0.12, "b")] and s.loop.pending() == 0
    s.loop.advance_to(10.0)
    assert s.drawn == [(0.12, "b")] and s.redraw.count == 1


def test_with_get_loop_none_every_event_draws_at_once():
    drawn = []
    r = Redraw(lambda: drawn.append(r.events), get_loop=lambda: None)
    for _ in range(3):
        r()
    assert drawn == [1, 2, 3] and (r.count, r.events) == (3, 3)


_DELAY_MS = 150
#: gaps between events in ms; exactly the delay is left out: the draw and the event are then due at the same
#: instant, and which goes first is the loop's choice, not the coalescing's
_gaps = hs.lists(hs.integers(0, 3 * _DELAY_MS).filter(lambda g: g != _DELAY_MS), min_size=0, max_size=40)


@settings(deadline=None, max_examples=300)
@given(_gaps)
def test_draws_are_the_gaps_longer_than_the_delay_plus_one(gaps):
    s = Slider(delay=_DELAY_MS)  # the fake clock counts ms: integer times, no round-off at the boundary
    times = list(itertools.accumulate(gaps, initial=0))
    for i, t in enumerate(times):
        s.move(t, i)
        assert len(s.drawn) == sum(g > _DELAY_MS for g in gaps[:i])  # a burst draws only once it is over
    s.loop.advance_to(times[-1] + 10 * _DELAY_MS)
    assert len(s.drawn) == s.redraw.count == sum(g > _DELAY_MS for g in gaps) + 1
    assert s.redraw.events == len(times)
    # each draw comes one delay after the last event of its burst and shows that event's value
    ends = [i for i, g in enumerate(gaps) if g > _DELAY_MS] + [len(times) - 1]
    assert s.drawn == [(times[i] + _DELAY_MS, i) for i in ends]
    assert s.drawn[-1][0] > times[-1] and s.drawn[-1][1] == len(times) - 1  # the last draw follows the last event


@pytest.fixture(scope="module")
def studies():
    return study_taus((0.3, 1.0), 64, 0)


def test_without_a_loop_every_event_draws_at_once():
    r = Redraw(lambda: None)
    for _ in range(3):
        r()
    assert (r.count, r.events) == (3, 3)


async def _until(condition, timeout=30.0):
    """Yield to the loop until ``condition()`` (a generous timeout: only a hang fails)."""
    loop = asyncio.get_running_loop()
    end = loop.time() + timeout
    while not condition():
        assert loop.time() < end, "timed out"
        await asyncio.sleep(0.01)


def test_a_burst_on_asyncio_loop_draws_once_with_the_last_value():
    seen = []
    state = {"value": 0}

    async def burst():
        r = Redraw(lambda: seen.append(state["value"]), delay=0.05)
        for i in range(20):  # no await in between: the loop cannot run the timer inside the burst
            state["value"] = i
            r()
        assert r.count == 0
        await _until(lambda: r.count)
        await asyncio.sleep(0.1)  # and nothing more comes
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
    from lagpair.plots.widgets.heuristics import HeuristicsExplorer

    box = HeuristicsExplorer(studies, beta=0.2).widget()
    text = box.children[1]
    assert "(&lt;R_tot&gt; = " in text.value and "<R_tot>" not in text.value
    assert box.redraw.count == 1


def test_heuristics_burst_in_a_kernel_like_loop_draws_once(studies):
    from lagpair.plots.widgets.heuristics import HeuristicsExplorer

    box = HeuristicsExplorer(studies, beta=0.2).widget()
    beta_slider = box.children[0].children[1]

    async def keys():
        for i in range(20):  # as ipykernel handling queued comm messages: no timer runs between them
            beta_slider.value = round(0.21 + 0.01 * i, 2)
        await _until(lambda: box.redraw.count == 2)
        await asyncio.sleep(2 * box.redraw.delay)  # and nothing more comes

    asyncio.run(keys())
    assert box.redraw.events == 20 and box.redraw.count == 2  # the first draw, then one for the burst
    assert "beta = 0.40" in box.children[1].value


def test_learning_explorer_new_tau_draws_once(tiny_study):
    from lagpair.study.config import StudyConfig
    from lagpair.plots.widgets.learning import learning_explorer

    st = {tau: tiny_study(StudyConfig(tau=tau, betas=(0.0, 0.3), episodes=40, seeds=2, validate=16, jobs=1))
          for tau in (0.3, 0.5)}
    box = learning_explorer(st)
    tau_w, beta_w = box.children[0].children
    beta_w.value = 1
    tau_w.value = 0.5
    assert box.redraw.count == 3 and beta_w.value == 1  # the same beta at the new tau


def test_learning_explorer_offers_the_observation_model(tiny_study):
    from lagpair.study.config import StudyConfig
    from lagpair.plots.widgets import learning as wl

    def study(tau, observation):
        return tiny_study(StudyConfig(tau=tau, betas=(0.0, 0.3), episodes=40, seeds=2, validate=16, jobs=1,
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
