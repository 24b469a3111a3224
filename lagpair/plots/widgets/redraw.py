"""Coalesced redraws for the live explorers: a burst of slider events draws once.

A slider moved by keyboard sends one value change per key press; drawing a
matplotlib figure for each (a few hundred milliseconds) queues as many full
redraws as presses.  :class:`Redraw` waits until the events stop for
:data:`DELAY` seconds, then draws once, with the sliders' latest values.

The timer runs on the kernel's asyncio loop (ipykernel 7 handles widget
messages on it).  Where no loop is running in the calling thread -- a plain
Python session, pytest, the first draw of a cell executed by nbclient for the
book -- the draw happens at once, so a page built without a browser still
gets its figure.

The loop is looked up at each event by ``get_loop`` (default: the running
asyncio loop, or None); a test passes a fake loop whose clock it advances by
hand.  All the loop must offer is ``call_later(delay, callback)`` returning a
handle with ``cancel()``.
"""
from __future__ import annotations

import asyncio

__all__ = ["DELAY", "Redraw"]

#: Quiet time (s) after the last slider event before drawing: longer than the ~30 ms between auto-repeated key
#: presses, short enough that a single move still feels immediate.
DELAY = 0.15


def running_loop():
    """The asyncio loop running in this thread, or None."""
    try:
        return asyncio.get_running_loop()
    except RuntimeError:  # no event loop in this thread: nothing would run a timer
        return None


class Redraw:
    """Call ``draw()`` once per burst of events; ``count`` is the number of draws done so far.

    Use an instance as the ``observe`` callback of every slider; :meth:`now`
    draws at once (and cancels a pending draw).  ``get_loop()`` gives the loop
    that runs the timer at each event, or None to draw at once (default:
    :func:`running_loop`).
    """

    def __init__(self, draw, delay: float = DELAY, get_loop=running_loop):
        self.draw = draw
        self.delay = float(delay)
        self.get_loop = get_loop
        self.count = 0
        self.events = 0
        self._pending = None

    def now(self, *_):
        self.cancel()
        self.count += 1
        self.draw()

    def cancel(self):
        if self._pending is not None:
            self._pending.cancel()
            self._pending = None

    def __call__(self, *_):
        self.events += 1
        loop = self.get_loop()
        if loop is None:
            self.now()
            return
        self.cancel()
        self._pending = loop.call_later(self.delay, self._fire)

    def _fire(self):
        self._pending = None
        self.now()
