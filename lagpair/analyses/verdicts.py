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


from lagpair._runtime.checks import (check_count, check_finite, check_in_range, check_int,
                                     check_nonnegative, check_text, fail)

__all__ = ["Z", "POWER_Z", "NOT_RESOLVED", "MAX_Z", "Verdict", "verdict", "table", "check_z",
           "check_study", "check_studies", "check_study_dict", "check_verdicts"]

#: A difference counts beyond Z standard errors (the one rule of evidence of the book).
Z = 3.0
#: The normal quantile of 80% power: a distance of (Z + POWER_Z) stderr from the threshold is called 80% of the time.
POWER_Z = 0.8416212335729143
#: The answer when the effect is within ``detectable`` of its threshold.
NOT_RESOLVED = "not resolved at this scale"
#: Largest z a verdict accepts: beyond 100 stderr every answer is "not resolved" on any feasible scale.
MAX_Z = 100.0
#: Most digits a verdict prints after the point (float64 holds about 17 significant digits).
MAX_DIGITS = 17


def _check_digits(digits) -> int:
    return check_int("digits", digits, 0, MAX_DIGITS)


def check_z(z, name: str = "z") -> float:
    """A threshold in standard errors: a real number in [0, :data:`MAX_Z`]."""
    return check_in_range(name, z, 0.0, MAX_Z)


def check_study(study, name: str = "study"):
    """``study`` a :class:`lagpair.study.result.Study` (what the analyses read of it exists)."""
    from lagpair.study.result import Study

    if not isinstance(study, Study):
        fail(name, "must be a Study (lagpair.study.result.Study, e.g. Study.load of a study file)",
             type(study).__name__)
    return study


def check_studies(studies, name: str = "studies", minimum: int = 1) -> list:
    """A list (or other iterable, not a string) of at least ``minimum`` Studies."""
    if isinstance(studies, (str, bytes, dict)) or not hasattr(studies, "__iter__"):
        fail(name, "must be a list of Studies", type(studies).__name__)
    studies = list(studies)
    if len(studies) < minimum:
        fail(name, f"must hold at least {minimum} Studies", len(studies))
    return [check_study(s, f"{name}[{i}]") for i, s in enumerate(studies)]


def check_study_dict(studies, name: str, key: str = "name") -> dict:
    """A dict {``key``: Study}."""
    if not isinstance(studies, dict):
        fail(name, f"must be a dict {{{key}: Study}}", type(studies).__name__)
    for k, st in studies.items():
        check_study(st, f"{name}[{k!r}]")
    return studies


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
        # numbers of any real type (Python or NumPy, not bools or strings) are held as floats
        object.__setattr__(self, "question", check_text("question", self.question))
        object.__setattr__(self, "effect", check_finite("effect", self.effect))
        object.__setattr__(self, "stderr", check_nonnegative("stderr", self.stderr))
        object.__setattr__(self, "threshold", check_finite("threshold", self.threshold))
        object.__setattr__(self, "z", check_z(self.z))
        if isinstance(self.labels, str) or not isinstance(self.labels, (tuple, list)) or len(self.labels) != 2 \
                or not all(isinstance(w, str) for w in self.labels):
            fail("labels", "must be two words, for yes and for no", self.labels)
        object.__setattr__(self, "labels", tuple(self.labels))
        object.__setattr__(self, "scale", check_text("scale", self.scale))
        if self.n is not None:
            object.__setattr__(self, "n", check_count("n", self.n, 1))
        if not math.isfinite(self.mde80):  # z stderr beyond float64
            fail("stderr", f"must keep (z + {POWER_Z:.2f}) stderr finite", self.stderr)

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
        |effect - threshold|) detectable at 80% power, at least 1; None without ``n``, for a zero distance or
        a measured one below 1e-150 (z + 0.84) stderr; a ValueError naming ``distance`` for a given one."""
        d = abs(self.margin) if distance is None else abs(check_finite("distance", distance))
        if self.n is None or d == 0.0 or self.stderr == 0.0:
            return None
        ratio = self.mde80 / d
        if not ratio < 1e150:  # n ratio^2 beyond float64: no number of samples is a useful answer
            if distance is None:  # a measured margin that small is as good as none
                return None
            fail("distance", f"must be at least 1e-150 (z + {POWER_Z:.2f}) stderr to be detectable with a finite "
                             f"number of samples", distance)
        return max(1, int(math.ceil(self.n * ratio * ratio)))

    def text(self, digits: int = 4) -> str:
        """One line: the question, the effect +- stderr against the threshold, what is detectable, the answer."""
        digits = _check_digits(digits)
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
    """:class:`Verdict` from plain numbers (numpy scalars accepted); a ValueError naming the argument otherwise."""
    return Verdict(question, effect, stderr, threshold, z, labels, scale, n)


def table(verdicts, digits: int = 4, caption: str | None = None):
    """Verdicts as a :class:`~lagpair.analyses.tables.Table`: question, effect +- stderr, threshold, detectable,
    answer (Markdown in the page, aligned text elsewhere)."""
    from lagpair.analyses.tables import Table

    digits = _check_digits(digits)
    verdicts = list(check_verdicts(verdicts))
    if caption is not None:
        check_text("caption", caption)
    rows = [[v.question, f"{v.effect:+.{digits}f} ± {v.stderr:.{digits}f}", f"{v.threshold:+.{digits}f}",
             f"{v.detectable:.{digits}f}", v.answer] for v in verdicts]
    return Table(["question", "effect ± stderr", "threshold", "detectable", "answer"], rows, caption)


def check_verdicts(verdicts, name: str = "verdicts"):
    """``verdicts`` an iterable of :class:`Verdict` (not a string, not one Verdict alone)."""
    if isinstance(verdicts, (str, bytes, Verdict)) or not hasattr(verdicts, "__iter__"):
        fail(name, "must be a list of Verdicts", type(verdicts).__name__)
    verdicts = list(verdicts)
    for i, v in enumerate(verdicts):
        if not isinstance(v, Verdict):
            fail(f"{name}[{i}]", "must be a Verdict", type(v).__name__)
    return verdicts
