"""Every verdict of the book, in one form: the effect, its standard error, the threshold it is judged against,
and the smallest effect the test can detect at the scale used.

A verdict answers "is the effect above the threshold?" from an estimate ``effect`` with standard error
``stderr`` (a paired one wherever the two sides share flows, :mod:`lagpair.study.validation`):

* "yes" when effect - threshold > z stderr;
* "no" when effect - threshold < -z stderr;
* "not resolved at this scale" otherwise: the difference from the threshold is within what the flows
  sampled can tell apart.  Never "yes" or "no" then, and never "equal".

``detectable`` = z stderr is the smallest distance from the threshold that the test can call at all (a true
distance equal to it is called half the time, one of (z + 0.84) stderr 80% of the time: :attr:`Verdict.mde80`).
It shrinks as 1/sqrt(flows), so a "not resolved" says how many more flows would settle it
(:meth:`Verdict.flows_to_detect`).

:data:`Z` = 3 is the book's one rule of evidence: with a normal estimate a false "yes" (or "no") has
probability 0.13% per verdict, small enough that the few dozen verdicts of a chapter are unlikely to hold a
false one (about 3% for 24 independent verdicts).
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from lagpair._runtime.checks import check_in_range, fail

__all__ = ["Z", "POWER_Z", "NOT_RESOLVED", "Verdict", "verdict", "count_verdict", "table"]

#: A difference counts beyond Z standard errors (the one rule of evidence of the book).
Z = 3.0
#: The normal quantile of 80% power: a distance of (Z + POWER_Z) stderr from the threshold is called 80% of the time.
POWER_Z = 0.8416212335729143
#: The answer when the effect is within ``detectable`` of its threshold.
NOT_RESOLVED = "not resolved at this scale"


@dataclass(frozen=True)
class Verdict:
    """One verdict (module docstring): ``question`` asks whether ``effect`` exceeds ``threshold``.

    ``labels``: the words for "yes" and "no" ("better", "worse" for a comparison); ``scale``: what the
    estimate rests on (flows, runs), printed with it; ``n``: the number of independent samples behind
    ``stderr`` (flows, or replications), for :meth:`flows_to_detect`.
    """

    question: str
    effect: float
    stderr: float
    threshold: float = 0.0
    z: float = Z
    labels: tuple = ("yes", "no")
    scale: str = ""
    n: int | None = None

    def __post_init__(self):
        for name in ("effect", "stderr", "threshold"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value):
                fail(name, "must be a finite number", value)
            object.__setattr__(self, name, float(value))
        if self.stderr < 0:
            fail("stderr", "must be >= 0", self.stderr)
        object.__setattr__(self, "z", check_in_range("z", self.z, 0.0, 100.0))
        if len(self.labels) != 2 or not all(isinstance(w, str) for w in self.labels):
            fail("labels", "must be two words, for yes and for no", self.labels)
        object.__setattr__(self, "labels", tuple(self.labels))

    @property
    def margin(self) -> float:
        """effect - threshold."""
        return self.effect - self.threshold

    @property
    def detectable(self) -> float:
        """The smallest |effect - threshold| the test can call: z stderr."""
        return self.z * self.stderr

    @property
    def mde80(self) -> float:
        """The distance from the threshold called with probability 80%: (z + 0.84) stderr."""
        return (self.z + POWER_Z) * self.stderr

    @property
    def resolved(self) -> bool:
        """Whether |effect - threshold| exceeds :attr:`detectable` (an exact tie, stderr 0, is resolved)."""
        if self.stderr == 0.0:
            return self.margin != 0.0
        return abs(self.margin) > self.detectable

    @property
    def answer(self) -> str:
        """labels[0] ("yes"), labels[1] ("no") or :data:`NOT_RESOLVED` (module docstring)."""
        if not self.resolved:
            return NOT_RESOLVED
        return self.labels[0] if self.margin > 0 else self.labels[1]

    def flows_to_detect(self, distance: float | None = None) -> int | None:
        """How many samples (``n`` scaled as 1/stderr^2) would make ``distance`` (default: the measured
        |effect - threshold|) detectable at 80% power; None without ``n`` or for a zero distance."""
        d = abs(self.margin) if distance is None else abs(float(distance))
        if self.n is None or d == 0.0 or self.stderr == 0.0:
            return None
        return int(math.ceil(self.n * (self.mde80 / d) ** 2))

    def text(self, digits: int = 4) -> str:
        """One line: the question, the effect +- stderr against the threshold, what is detectable, the answer."""
        f = f"{{:+.{digits}f}}"
        thr = "" if self.threshold == 0.0 else f" against {f.format(self.threshold)}"
        scale = f" ({self.scale})" if self.scale else ""
        return (f"{self.question}: {f.format(self.effect)} +- {self.stderr:.{digits}f}{thr}; detectable "
                f"{self.detectable:.{digits}f} (z = {self.z:g}){scale}: {self.answer}")

    def to_dict(self) -> dict:
        """Every field and property, JSON-ready."""
        return {**asdict(self), "labels": list(self.labels), "margin": self.margin, "detectable": self.detectable,
                "mde80": self.mde80, "answer": self.answer}


def verdict(question: str, effect: float, stderr: float, threshold: float = 0.0, z: float = Z,
            labels=("yes", "no"), scale: str = "", n: int | None = None) -> Verdict:
    """:class:`Verdict` from plain numbers (numpy scalars accepted)."""
    return Verdict(question, float(effect), float(stderr), float(threshold), float(z), tuple(labels), scale,
                   None if n is None else int(n))


def count_verdict(question: str, values, threshold: float, z: float = Z, scale: str = "") -> Verdict:
    """A verdict on a quantity measured once per independent replication of a whole protocol (a count such as
    the number of dominated heuristics, a gain): the effect is the mean of ``values``, its stderr the sample
    standard deviation over sqrt(len); at least 2 values."""
    vals = [float(v) for v in values]
    if len(vals) < 2 or not all(math.isfinite(v) for v in vals):
        fail("values", "must be at least 2 finite numbers (one per replication)", values)
    mean = sum(vals) / len(vals)
    sd = math.sqrt(sum((v - mean) ** 2 for v in vals) / (len(vals) - 1))
    return verdict(question, mean, sd / math.sqrt(len(vals)), threshold, z, scale=scale, n=len(vals))


def table(verdicts, digits: int = 4, caption: str | None = None):
    """Verdicts as a :class:`~lagpair.analyses.tables.Table`: question, effect +- stderr, threshold, detectable,
    answer (Markdown in the page, aligned text elsewhere)."""
    from lagpair.analyses.tables import Table

    rows = [[v.question, f"{v.effect:+.{digits}f} ± {v.stderr:.{digits}f}", f"{v.threshold:+.{digits}f}",
             f"{v.detectable:.{digits}f}", v.answer] for v in verdicts]
    return Table(["question", "effect ± stderr", "threshold", "detectable", "answer"], rows, caption)
