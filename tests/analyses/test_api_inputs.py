"""The analysis API's inputs (lagpair.analyses: verdicts, forecast, knowledge, claims, headlines, decision_time):
every bad value gives one one-line ValueError that names its parameter, never another exception, a NaN, an inf
or a negative count; valid values keep the answers' own properties."""
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from lagpair.analyses import claims as cl
from lagpair.analyses import decision_time as dt
from lagpair.analyses import estimates as es
from lagpair.analyses import forecast as fc
from lagpair.analyses import headlines as hl
from lagpair.analyses import knowledge as kn
from lagpair.analyses import verdicts as vd
from lagpair.study.result import Study

STUDY_FILE = Path(__file__).resolve().parents[2] / "book" / "data" / "paper" / "morl_tau0.3.npz"
FUZZ = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


def refused(name: str, call, *args, **kwargs) -> str:
    """Call, expect one ValueError whose one-line message starts with ``name:``; return the message."""
    with pytest.raises(ValueError) as err:
        call(*args, **kwargs)
    msg = str(err.value)
    assert "\n" not in msg, msg
    assert msg.startswith(f"{name}:") or msg.startswith(f"{name}["), msg
    return msg


# ---------------------------------------------------------------------------
# strategies of bad values
# ---------------------------------------------------------------------------

non_finite = st.sampled_from([math.nan, math.inf, -math.inf, np.float64("nan"), np.float32("inf")])
not_numbers = st.one_of(st.text(max_size=5), st.none(), st.booleans(), st.just([1.0]), st.just({}),
                        st.just(1 + 2j), st.just(object()))
#: Anything that is not a finite real number.
bad_reals = st.one_of(non_finite, not_numbers)
#: Anything that is not a z in [0, 100].
bad_z = st.one_of(bad_reals, st.floats(max_value=-1e-9, allow_nan=False, allow_infinity=False),
                  st.floats(min_value=100.01, max_value=1e300), st.integers(min_value=101, max_value=10**30))
#: Anything that is not a count >= 1.
bad_counts = st.one_of(st.integers(max_value=0), st.integers(min_value=10**10, max_value=10**40),
                       st.floats(min_value=0.01, max_value=1e6).filter(lambda x: not x.is_integer()),
                       bad_reals, st.just(np.int64(-5)))
#: Anything that is not a number of digits (0..17).
bad_digits = st.one_of(st.integers(max_value=-1), st.integers(min_value=18, max_value=10**20), bad_reals,
                       st.just(2.5))
#: Anything that is not a beta in [0, MAX_BETA].
bad_betas = st.one_of(bad_reals, st.floats(max_value=-1e-9, allow_nan=False, allow_infinity=False),
                      st.floats(min_value=1.01e6, max_value=1e300), st.just("0.3"))
#: Arrays of per-flow values that are not arrays of finite reals.
bad_arrays = st.one_of(st.just("abc"), st.just([[1.0, 2.0], [3.0]]), st.just([1.0, math.nan, 2.0]),
                       st.just(np.array([1.0, math.inf, 0.0])), st.just([True, False, True]),
                       st.just(np.array([1 + 1j, 2, 3])), st.just(np.array(["a", "b", "c"])), st.just(None),
                       st.just(object()))
finite = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False)
stderrs = st.floats(min_value=0.0, max_value=1e3, allow_nan=False)


# ---------------------------------------------------------------------------
# verdicts
# ---------------------------------------------------------------------------

@FUZZ
@given(field=st.sampled_from(["effect", "stderr", "threshold"]), value=bad_reals)
def test_verdict_numbers(field, value):
    args = {"effect": 0.1, "stderr": 0.01, "threshold": 0.0, field: value}
    refused(field, vd.Verdict, "q", **args)
    refused(field, vd.verdict, "q", **args)


@FUZZ
@given(value=bad_z)
def test_verdict_z(value):
    refused("z", vd.Verdict, "q", 0.1, 0.01, z=value)
    refused("z", vd.verdict, "q", 0.1, 0.01, z=value)


@FUZZ
@given(value=st.one_of(bad_counts, st.just(-5)).filter(lambda v: v is not None))
def test_verdict_n_is_a_positive_count(value):
    refused("n", vd.Verdict, "q", 0.1, 0.01, n=value)


@FUZZ
@given(question=st.one_of(st.integers(), st.none(), st.just(["q"])), scale=st.one_of(st.integers(), st.none()),
       labels=st.one_of(st.just("ab"), st.just(("yes",)), st.just((1, 2)), st.integers(), st.none()))
def test_verdict_words(question, scale, labels):
    refused("question", vd.Verdict, question, 0.1, 0.01)
    refused("scale", vd.Verdict, "q", 0.1, 0.01, scale=scale)
    refused("labels", vd.Verdict, "q", 0.1, 0.01, labels=labels)


def test_verdict_accepts_numpy_numbers():
    v = vd.Verdict("q", np.int64(3), np.float32(0.5), np.int32(1), np.int64(3), n=np.int64(100))
    assert (v.effect, v.stderr, v.threshold, v.z, v.n) == (3.0, 0.5, 1.0, 3.0, 100)
    assert isinstance(v.effect, float) and isinstance(v.n, int)
    assert vd.Verdict("q", 3, 1).answer == vd.verdict("q", np.int64(3), np.int64(1)).answer


def test_negative_n_is_refused_not_a_negative_count():
    refused("n", vd.Verdict, "q", 0.1, 0.01, n=-5)


@FUZZ
@given(value=bad_reals.filter(lambda v: v is not None))  # None: the measured margin
def test_flows_to_detect_distance(value):
    refused("distance", vd.Verdict("q", 0.1, 0.01, n=100).flows_to_detect, value)


def test_flows_to_detect_too_small_a_distance():
    refused("distance", vd.Verdict("q", 0.1, 1.0, n=100).flows_to_detect, 1e-300)


@FUZZ
@given(digits=bad_digits)
def test_digits(digits):
    v = vd.Verdict("q", 0.1, 0.01)
    refused("digits", v.text, digits)
    refused("digits", vd.table, [v], digits)


@FUZZ
@given(verdicts=st.one_of(st.just("abc"), st.integers(), st.just([1, 2]), st.just(vd.Verdict("q", 1, 1))))
def test_table_takes_verdicts(verdicts):
    refused("verdicts", vd.table, verdicts)


@FUZZ
@given(effect=finite, stderr=stderrs, threshold=finite, z=st.floats(min_value=0, max_value=100), n=st.integers(1, 10**6))
def test_a_verdict_answers_from_its_margin(effect, stderr, threshold, z, n):
    v = vd.verdict("q", effect, stderr, threshold, z, n=n)
    assert v.detectable <= v.mde80 and v.detectable >= 0
    if v.answer == vd.NOT_RESOLVED:
        assert abs(v.margin) <= v.detectable
    else:
        assert abs(v.margin) > v.detectable or v.stderr == 0.0
        assert (v.answer == "yes") == (v.margin > 0)
    m = v.flows_to_detect()
    assert m is None or (isinstance(m, int) and m >= 1)
    assert "\n" not in v.text()


# ---------------------------------------------------------------------------
# forecast: gap_fraction, gains and the arguments of the forecast passes
# ---------------------------------------------------------------------------

def _flows(V=50, seed=0):
    rng = np.random.default_rng(seed)
    H = rng.normal(size=V)
    return H, H + 1.0 + 0.1 * rng.normal(size=V)


@FUZZ
@given(which=st.sampled_from(["policy_R_tot", "heuristic_R_tot", "forecast_R_tot"]), value=bad_arrays)
def test_gap_fraction_arrays(which, value):
    H, F = _flows()
    args = {"policy_R_tot": H + 0.5, "heuristic_R_tot": H, "forecast_R_tot": F, which: value}
    refused(which, fc.gap_fraction, **args)


def test_gap_fraction_without_a_way_or_beyond_float64():
    H, F = _flows()
    refused("forecast_R_tot", fc.gap_fraction, H + 0.5, H, H)  # F = H: 0 / 0
    refused("forecast_R_tot", fc.gap_fraction, H + 0.5, H, H - 1.0)  # a way of negative length
    refused("forecast_R_tot", fc.gap_fraction, H + 1e300, H, H + 1e-300)  # inf
    refused("policy_R_tot", fc.gap_fraction, H[:10], H, F)
    refused("heuristic_R_tot", fc.gap_fraction, H[:1], H[:1], F[:1])
    refused("heuristic", fc.gap_fraction, H, H, F, heuristic="best")


@FUZZ
@given(g=st.floats(min_value=-3, max_value=3), V=st.integers(2, 200), seed=st.integers(0, 2**32))
def test_gap_fraction_of_an_exact_mixture_is_its_weight(g, V, seed):
    H, F = _flows(V, seed)
    gap = fc.gap_fraction(H + g * (F - H), H, F)
    assert gap.fraction[0] == pytest.approx(g, abs=1e-9)
    assert gap.stderr[0] == pytest.approx(0.0, abs=1e-6)
    assert np.isfinite(gap.reach_stderr) and gap.reach > 0


@FUZZ
@given(value=st.one_of(bad_counts, st.integers(82, 10**6)))
def test_gains_n_heuristics(value):
    refused("n_heuristics", fc.gains, [], 0.0, value)


@FUZZ
@given(value=st.one_of(st.just([]), st.just("abc"), st.integers(), st.just([1, 2]), st.none()))
def test_gains_forecasts(value):
    refused("forecasts", fc.gains, value, 0.0)


@FUZZ
@given(name=st.sampled_from(["beta", "n_flows", "seed", "start", "stream"]), data=st.data())
def test_forecast_arguments(name, data):
    bad = {"beta": bad_betas, "n_flows": st.one_of(bad_counts, st.just(1)),
           "seed": st.one_of(st.integers(max_value=-1), bad_reals), "start": st.one_of(st.integers(max_value=-1),
                                                                                       st.just(7), bad_reals),
           "stream": st.one_of(st.just("nonsense"), st.integers(max_value=-1))}[name]
    value = data.draw(bad)
    args = {"beta": 0.0, "n_flows": 64, "seed": 0, "stream": "test", "start": 0, name: value}
    refused(name, fc.forecast_episodes, None, **args)
    args["betas"] = [args.pop("beta")]
    refused(name, fc.forecast_taus, [None], **args)


def test_forecast_params_list():
    refused("params_list", fc.forecast_taus, 3, [0.0])
    refused("params_list", fc.forecast_taus, "tau=0.3", [0.0])


# ---------------------------------------------------------------------------
# knowledge: labels, settling and a Knowledge's look-ups
# ---------------------------------------------------------------------------

@pytest.fixture(scope="module")
def knowledge():
    """A small Knowledge of made-up per-flow values (the look-ups do not care how they were computed)."""
    rng = np.random.default_rng(0)
    rows = ("paper", "fine") + kn.REFERENCE_ROWS
    T, B, V = 2, 2, 40
    R = rng.normal(size=(T, B, len(rows), V))
    R[:, :, rows.index("forecast")] += 2.0  # the forecast well above the heuristic
    return kn.Knowledge.from_flows(np.array([0.3, 1.0]), np.array([0.0, 0.3]), rows, R, np.zeros((T, B), dtype=int),
                                   {"paper": 16, "fine": 64}, {"paper": 100, "fine": 100},
                                   {"paper": 1.0, "fine": 1.0}, 0.7, 0)


@FUZZ
@given(tau=st.one_of(bad_reals, st.just("0.3"), st.just(0.0), st.just(-1.0), st.just(0.5)))
def test_knowledge_tau(knowledge, tau):
    refused("tau", knowledge.gain, "fine", "paper", tau, 0.0)


@FUZZ
@given(beta=st.one_of(bad_betas, st.just(0.7)))
def test_knowledge_beta(knowledge, beta):
    refused("beta", knowledge.mean, "fine", 0.3, beta)
    refused("beta", kn.gains_table, knowledge, beta)


@FUZZ
@given(row=st.one_of(st.just("coarse"), st.integers(), st.none(), st.just(["paper"])))
def test_knowledge_row(knowledge, row):
    refused("row", knowledge.mean, row, 0.3, 0.0)
    refused("row", knowledge.knowledge_gains, row)
    refused("row", knowledge.learning_gains, row)


@FUZZ
@given(level=st.one_of(bad_reals, st.just(1.0), st.just(0.2)))
def test_knowledge_levels(knowledge, level):
    refused("level", knowledge.knowledge_gains, "fine", level)
    refused("level", knowledge.learning_gains, "fine", level)
    refused("level", knowledge.claim, None, level)


@FUZZ
@given(digits=bad_digits)
def test_knowledge_tables_digits(knowledge, digits):
    refused("digits", kn.gains_table, knowledge, 0.0, digits=digits)
    refused("digits", kn.fractions_table, knowledge, 0.0, digits=digits)


@FUZZ
@given(value=st.one_of(st.integers(), st.none(), st.just({}), st.just("Knowledge")))
def test_knowledge_tables_take_a_knowledge(value):
    refused("kn", kn.learning_table, value)
    refused("kn", kn.models_table, value)


@FUZZ
@given(label=st.one_of(st.integers(), st.none(), st.just("paper, coarse"), st.just("nonsense"), st.just(["fine"])))
def test_learner_labels(label):
    with pytest.raises(ValueError) as err:
        kn.learner_of(label)
    # "paper, coarse" is a well-formed label of a learner that cannot be: the paper's 16 states are not coarse-coded
    named = "coding" if label == "paper, coarse" else "label"
    assert str(err.value).split(":")[0] == named and "\n" not in str(err.value)


@FUZZ
@given(which=st.sampled_from(["differences", "stderrs", "checkpoints"]), value=bad_arrays)
def test_settled_at_arrays(which, value):
    args = {"differences": [0.1, 0.0, 0.0], "stderrs": [0.1, 0.1, 0.1], "checkpoints": [10, 20, 30], which: value}
    refused(which, kn.settled_at, **args)


def test_settled_at_shapes_and_signs():
    refused("stderrs", kn.settled_at, [0.1, 0.0], [0.1, 0.1, 0.1], [1, 2, 3])
    refused("stderrs", kn.settled_at, [0.1, 0.0, 0.0], [0.1, -0.1, 0.1], [1, 2, 3])
    refused("level", kn.settled_at, [0.1, 0.0, 0.0], [0.1, 0.1, 0.1], [1, 2, 3], level=-1)


def test_knowledge_fraction_interval_holds_its_estimate(knowledge):
    g = knowledge.fraction("fine", 0.3, 0.0)
    assert np.isfinite(g.fraction).all() and (g.stderr >= 0).all() and g.reach > 0


@FUZZ
@given(studies=st.one_of(st.integers(), st.just({}), st.just({"paper": 3}), st.just({"paper": {"0.3": 1}}),
                         st.just({"nonsense": {}}), st.just([1, 2])))
def test_compare_studies(studies):
    refused("studies", kn.compare, studies)


# ---------------------------------------------------------------------------
# claims, headlines, decision_time on a real study (the committed paper-scale one at tau = 0.3)
# ---------------------------------------------------------------------------

@pytest.fixture(scope="module")
def study():
    return Study.load(STUDY_FILE)


not_a_study = st.one_of(st.integers(), st.none(), st.text(max_size=3), st.just({}), st.just([1]))


@FUZZ
@given(value=not_a_study)
def test_study_functions_take_a_study(value):
    for call in (cl.claims, cl.claims_report, cl.results_table, cl.summary_values, cl.verdict_lists,
                 cl.top_tables, cl.heights_above_tau0_line, hl.gain_over_naive, hl.dominated_count, hl.headlines,
                 hl.selection_bias, dt.front_points):
        refused("study", call, value)
    refused("studies", hl.protocol_spread, [value, value])
    refused("baseline", hl.open_choice_shifts, value, {})
    refused("grid", dt.improvement, {0.3: value})


@FUZZ
@given(z=bad_z)
def test_study_functions_z(study, z):
    for call in (cl.claims, cl.summary_values, cl.tau0_line_verdicts, hl.gain_over_naive):
        refused("z", call, study, z=z)
    refused("z", hl.gain_over_best_heuristic, study, 0.3, z)


@FUZZ
@given(beta=st.one_of(bad_betas, st.just(0.123)))
def test_study_functions_beta(study, beta):
    refused("beta", hl.gain_over_best_heuristic, study, beta)
    refused("beta", hl.headlines, study, beta)
    refused("beta", dt.same_best_table, study, study, beta)


@FUZZ
@given(threshold=bad_reals)
def test_thresholds(study, threshold):
    refused("threshold", hl.gain_over_best_heuristic, study, 0.3, threshold=threshold)


@FUZZ
@given(grid=st.one_of(st.just({}), st.integers(), st.just({"0.3": None}), st.just([1])))
def test_grids(study, grid):
    refused("grid", dt.improvement, grid)
    refused("grid", dt.gains, grid)


def test_grid_keys_are_decision_times(study):
    refused("grid", dt.improvement, {"0.3": study})
    refused("grid", dt.improvement, {-0.3: study})


@FUZZ
@given(value=st.one_of(bad_counts, st.just(1)))
def test_counts(study, value):
    refused("draws", hl.selection_bias, study, draws=value)
    refused("n_batches", dt.hypervolumes, {0.3: study}, n_batches=value)


@FUZZ
@given(index=st.one_of(st.integers(max_value=-1), st.integers(min_value=100), bad_reals, st.just("0")))
def test_beta_index(study, index):
    refused("beta_index", dt.gains_across_taus, {0.3: study}, index)


@FUZZ
@given(points=st.one_of(bad_arrays, st.just(np.zeros((3, 3))), st.just(np.zeros((0, 2)))))
def test_fronts(points):
    refused("points", dt.front_of, points)
    refused("front", dt.bend, points)


def test_replications_and_variants(study):
    refused("studies", hl.protocol_spread, [study])
    refused("variants", hl.open_choice_shifts, study, [study])
    refused("variants", es.choice_band, study, {"c": 3}, 0.3)
    refused("studies", es.replications, [study], 0.3)


def test_valid_answers_hold_their_estimates(study):
    v = hl.gain_over_best_heuristic(study, 0.3)
    assert v.effect - v.detectable <= v.effect <= v.effect + v.detectable
    g = hl.gain_over_naive(study)
    assert np.isfinite(g["relative"]) and g["relative_stderr"] >= 0
    assert 0 <= hl.dominated_count(study) <= 81


@FUZZ
@given(value=st.one_of(st.integers(), st.none(), st.just({}), st.just({"gain": {}}), st.just([1])))
def test_tables_of_results(value):
    refused("spread", hl.spread_table, value)
    refused("result", kn.claim_table, value)
    refused("result", dt.gains_table, value)
    if value != {}:  # no variants: an empty table
        refused("shifts", hl.shifts_table, value)


@FUZZ
@given(which=st.sampled_from(["observations", "episodes", "checkpoints"]),
       value=st.one_of(st.none(), st.integers(max_value=0), st.just("fine"), st.just({}), st.just([]),
                       st.just(["nonsense"]), st.just([0]), st.just([10**9]), non_finite))
def test_settling_arguments(which, value):
    args = {"observations": ["paper"], "params": None, "betas": [0.0], "episodes": 10, "checkpoints": [5],
            which: value}
    if which == "observations" and isinstance(value, list) and not value:  # no learner: nothing to learn, an empty answer
        assert kn.settling(**args) == {}
        return
    msg = refused(which if which != "observations" or not isinstance(value, list) else "label", kn.settling, **args)
    assert msg


@FUZZ
@given(folder=st.one_of(st.none(), st.integers(), st.just([1])), taus=st.one_of(st.none(), st.just("0.3"),
                                                                                st.just([-1.0]), st.just(["a"])))
def test_load_grid_arguments(folder, taus):
    refused("folder", dt.load_grid, folder, [0.3])
    refused("taus", dt.load_grid, STUDY_FILE.parent, taus)


def test_z_score_of_exact_differences_is_finite():
    assert cl._z_score(0.0, 0.0) == 0.0  # one table against itself
    assert cl._z_score(0.2, 0.0) == vd.MAX_Z and cl._z_score(-0.2, 0.0) == -vd.MAX_Z
    assert cl._z_score(0.2, 0.1) == pytest.approx(2.0)
