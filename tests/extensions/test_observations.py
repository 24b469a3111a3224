"""The observation models of the extensions (conventions.OBSERVATION): states of known gradients worked by hand,
each kernel against its NumPy reference, the paper model unchanged, learning against the plain reference learner, lifted heuristics
identical to the 16-state ones, the configuration's one error line, the Gymnasium option and the study file."""
import numpy as np
import pytest

from lagpair import conventions as cv
from lagpair.study.config import StudyConfig
from lagpair.extensions import evaluate, learn
from lagpair.extensions.kernels import learn_reference
from lagpair.extensions.observations import OBSERVERS, lift, observation_of, paper_state
from lagpair.model.linear import flow_maps, observe
from lagpair.model.params import ControlParams
from lagpair.control.policies import all_heuristics
from lagpair.study.validation import validate_policies

RICH = ("fine", "vorticity", "prev_action", "change")
#: The models of the present flow: every state determines its paper state ("ahead" sees the coming flow).
PRESENT = tuple(o for o in cv.OBSERVATIONS if o not in cv.COMING_OBSERVATIONS)
C = cv.C_STATE  # 2.8


def _model(observation):
    return ControlParams(observation=observation).model()


def observe_model(model, G, j, rx, ry, prev_action, prx, pry):
    """The state of ``model``'s observation model at t_j: its kernel (``extensions.observations.OBSERVERS``)."""
    return OBSERVERS[cv.OBSERVATIONS[model.observation]](model, G, j, rx, ry, prev_action, prx, pry)


def first_observation(model, G, rx, ry):
    """The state at t_0: no previous action but ``conventions.FIRST_PREV_ACTION``, no change."""
    return observe_model(model, G, 0, rx, ry, cv.FIRST_PREV_ACTION, rx, ry)


def _G(*rows):
    """Rows (G_00, G_01, G_10, G_11) of consecutive decisions, the layout of lagpair.model.linear."""
    return np.array(rows, dtype=float)


def test_sizes_and_codes():
    assert cv.OBSERVATIONS == ("paper", "fine", "vorticity", "prev_action", "change", "ahead")
    assert cv.COMING_OBSERVATIONS == ("ahead",) and PRESENT == cv.OBSERVATIONS[:5]
    for name in cv.OBSERVATIONS:
        p = ControlParams(observation=name)
        m = p.model()
        assert m.observation == cv.OBSERVATIONS.index(name) and m.n_states == p.n_states
    assert [ControlParams(observation=n).n_states for n in cv.OBSERVATIONS] == [16, 64, 64, 240, 64, 16]
    assert ControlParams().observation == "paper" and StudyConfig().observation == "paper"
    assert cv.fine_cuts(C).tolist() == [-5.6, -2.8, -1.4, 0.0, 1.4, 2.8, 5.6]
    assert cv.vorticity_cuts(C).tolist() == [-5.6, 0.0, 5.6]


def test_states_of_a_known_gradient_worked_by_hand():
    # G = [[3, 1], [-2, -3]] (zero divergence).  Along R = (1, 0): sigma_par = G_00 = 3 (paper level 3: >= c;
    # fine: above the cuts -5.6 .. 2.8, level 6), sigma_perp = G_10 = -2 (paper level 1; fine: above -5.6 and
    # -2.8, level 2), omega = G_10 - G_01 = -3 (cuts -5.6, 0, 5.6: level 1).  Paper state 4*3 + 1 = 13.
    G = _G((3.0, 1.0, -2.0, -3.0))
    want = {"paper": 13, "fine": 8 * 6 + 2, "vorticity": 4 * 13 + 1, "prev_action": 15 * 13 + 0, "change": 4 * 13}
    for name, s in want.items():
        assert first_observation(_model(name), G, 1.0, 0.0) == s, name
        assert observation_of(name, G[0].reshape(2, 2), np.array([1.0, 0.0])) == s, name
    # along R = (0, 2): n = (0, 1), n_perp = (-1, 0): sigma_par = G_11 = -3 (paper 0; fine: above -5.6 only, 1),
    # sigma_perp = -G_01 = -1 (paper 1; fine: above -5.6, -2.8, -1.4, level 3); omega = -3 whatever R
    want = {"paper": 1, "fine": 8 * 1 + 3, "vorticity": 4 * 1 + 1, "prev_action": 15, "change": 4}
    for name, s in want.items():
        assert first_observation(_model(name), G, 0.0, 2.0) == s, name
    # the memory models at a later decision (j = 1): previous action 7; the previous gradient 0 along (1, 0)
    # gave sigma_par = sigma_perp = 0: sigma_par rose (3 > 0), sigma_perp fell (-2 < 0)
    G2 = _G((0.0, 0.0, 0.0, 0.0), (3.0, 1.0, -2.0, -3.0))
    assert observe_model(_model("prev_action"), G2, 1, 1.0, 0.0, 7, 1.0, 0.0) == 15 * 13 + 7
    assert observe_model(_model("change"), G2, 1, 1.0, 0.0, 7, 1.0, 0.0) == 4 * 13 + 2 * 1 + 0
    # a previous gradient of -G along (1, 0): previous sigma_par = -3 (now 3: rose), sigma_perp = +2 (now -2: fell);
    # then the previous equal to the current: no change, both signs 0
    G3 = _G((-3.0, -1.0, 2.0, 3.0), (3.0, 1.0, -2.0, -3.0))
    assert observe_model(_model("change"), G3, 1, 1.0, 0.0, 0, 1.0, 0.0) == 4 * 13 + 2
    G4 = _G((3.0, 1.0, -2.0, -3.0), (3.0, 1.0, -2.0, -3.0))
    assert observe_model(_model("change"), G4, 1, 1.0, 0.0, 0, 1.0, 0.0) == 4 * 13
    # the same gradient along the previous R = (0, 1): previous sigma_par = -3 (now 3: rose), sigma_perp = -1
    # (now -2: fell)
    assert observe_model(_model("change"), G4, 1, 1.0, 0.0, 0, 0.0, 1.0) == 4 * 13 + 2


@pytest.mark.parametrize("x, paper_level, fine_level", [
    (-2 * C, 0, 1), (-C, 1, 2), (-0.5 * C, 1, 3), (0.0, 2, 4), (0.5 * C, 2, 5), (C, 3, 6), (2 * C, 3, 7),
    (np.nextafter(-2 * C, -np.inf), 0, 0), (np.nextafter(C, 0), 2, 5), (np.nextafter(2 * C, 0), 3, 6),
])
def test_the_cuts_edges(x, paper_level, fine_level):
    # G = diag(x, -x) along R = (1, 0): sigma_par = x, sigma_perp = 0 (paper level 2, fine level 4), omega = 0
    # (level 2).  A value on a cut goes up, in every model
    G = _G((x, 0.0, 0.0, -x))
    assert first_observation(_model("paper"), G, 1.0, 0.0) == 4 * paper_level + 2
    assert first_observation(_model("fine"), G, 1.0, 0.0) == 8 * fine_level + 4
    assert first_observation(_model("vorticity"), G, 1.0, 0.0) == 4 * (4 * paper_level + 2) + 2
    for name in PRESENT:
        assert first_observation(_model(name), G, 1.0, 0.0) == observation_of(name, G[0].reshape(2, 2), [1.0, 0.0])
    # "ahead" with the same gradient at the end of the coming interval: the paper's state, cut alike
    G2 = _G((0.0, 0.0, 0.0, 0.0), (x, 0.0, 0.0, -x))
    assert first_observation(_model("ahead"), G2, 1.0, 0.0) == 4 * paper_level + 2


@pytest.mark.parametrize("w, level", [(-2 * C, 1), (np.nextafter(-2 * C, -np.inf), 0), (0.0, 2), (-1e-300, 1),
                                      (2 * C, 3), (np.nextafter(2 * C, 0), 2)])
def test_vorticity_edges(w, level):
    # G = [[0, -w/2], [w/2, 0]], a solid-body rotation: omega = w, sigma_par = 0 and sigma_perp = w/2 along (1, 0)
    G = _G((0.0, -0.5 * w, 0.5 * w, 0.0))
    paper = first_observation(_model("paper"), G, 1.0, 0.0)
    assert first_observation(_model("vorticity"), G, 1.0, 0.0) == 4 * paper + level


def test_kernel_equals_numpy_reference_on_random_gradients():
    rng = np.random.default_rng(11)
    n = 3000
    # gradients of the flow's size, a tenth of them on a cut (sigma_par exactly c along R = (1, 0))
    G = rng.standard_normal((n, 2, 4)) * 5.0
    G[::10, 1, 0] = C
    R = rng.standard_normal((n, 2)) * 10.0 ** rng.uniform(-6, 6, (n, 1))
    R[::10] = (1.0, 0.0)
    Rp = rng.standard_normal((n, 2))
    a_prev = rng.integers(0, 15, n)
    for name in PRESENT:
        m = _model(name)
        got = np.array([observe_model(m, G[i], 1, R[i, 0], R[i, 1], a_prev[i], Rp[i, 0], Rp[i, 1]) for i in range(n)])
        want = observation_of(name, G[:, 1].reshape(n, 2, 2), R, a_prev, G[:, 0].reshape(n, 2, 2), Rp)
        assert np.array_equal(got, want), name
        assert got.min() >= 0 and got.max() < m.n_states
        # every richer state determines its paper state
        paper = np.array([observe(G[i], 1, R[i, 0], R[i, 1], C) for i in range(n)])
        assert np.array_equal(paper_state(name)[got], paper), name
        # the first decision: previous action passive, no change
        first = np.array([first_observation(m, G[i, 1:], R[i, 0], R[i, 1]) for i in range(n)])
        assert np.array_equal(first, observation_of(name, G[:, 1].reshape(n, 2, 2), R)), name


def test_paper_model_is_the_old_observe():
    rng = np.random.default_rng(2)
    m = _model("paper")
    for _ in range(500):
        G = rng.standard_normal((2, 4)) * 4.0
        R = rng.standard_normal(2)
        assert observe_model(m, G, 1, R[0], R[1], 3, 0.5, 0.5) == observe(G, 1, R[0], R[1], C)


def test_lift_and_paper_state():
    H = all_heuristics()
    for name in PRESENT:
        ps = paper_state(name)
        assert ps.shape == (ControlParams(observation=name).n_states,) and set(ps.tolist()) == set(range(16))
        assert np.array_equal(lift(H, name)[:, :], H[:, ps])
    assert np.array_equal(lift(H, "paper"), H)
    with pytest.raises(ValueError, match="16-state"):
        lift(np.zeros((2, 64), dtype=np.int64), "fine")


@pytest.mark.parametrize("name, episodes", [("fine", 40), ("vorticity", 40), ("prev_action", 270), ("change", 40)])
def test_learning_kernel_equals_reference_for_each_model(name, episodes):
    # prev_action crosses a block boundary (BLOCK = 256)
    p = ControlParams(observation=name)
    kernel = learn([0.0, 0.3], p, episodes=episodes, seed=5, run=2)
    ref = learn_reference([0.0, 0.3], p, episodes=episodes, seed=5, run=2)
    assert kernel.Q.shape == (2, p.n_states, 15)
    for field in ("Q", "visits", "R_lambda", "R_E"):
        assert np.array_equal(getattr(kernel, field), getattr(ref, field)), field
    assert kernel.policies.shape == (2, p.n_states)


def test_learning_other_tau_and_truncated_interval():
    p = ControlParams(tau=0.5, observation="change")  # 11 whole intervals
    assert np.array_equal(learn(1.0, p, episodes=30, seed=1, q0=-3.0).Q,
                          learn_reference(1.0, p, episodes=30, seed=1, q0=-3.0).Q)
    p = ControlParams(tau=0.4, observation="prev_action")  # 13 intervals and a last one of 0.3
    assert np.array_equal(learn(0.2, p, episodes=30, seed=3).Q, learn_reference(0.2, p, episodes=30, seed=3).Q)


def test_lifted_heuristics_evaluate_bit_for_bit_as_the_16_state_ones():
    H = all_heuristics()[::8]
    want = evaluate(H, ControlParams(), n_flows=300, seed=4)
    for name in RICH:
        got = evaluate(lift(H, name), ControlParams(observation=name), n_flows=300, seed=4)
        assert np.array_equal(got.R_lambda, want.R_lambda) and np.array_equal(got.R_E, want.R_E), name


def test_validation_reports_the_same_heuristics_whatever_the_observation():
    paper = validate_policies(all_heuristics()[:2], ControlParams(), n_flows=300, seed=1)
    for name in ("vorticity", "prev_action"):
        p = ControlParams(observation=name)
        table = np.random.default_rng(0).integers(0, 15, (1, p.n_states))
        m = validate_policies(np.vstack([lift(all_heuristics()[:2], name), table]), p, n_flows=300, seed=1)
        assert np.array_equal(m.y.mean, paper.y.mean) and np.array_equal(m.y.M2, paper.y.M2), name
        assert np.array_equal(m.x.mean[:2], paper.x.mean), name


def test_evaluation_of_a_rich_table_against_the_numpy_episode():
    from lagpair.model.actions import RELATIVE, SWIMMERS
    from lagpair.extensions.observations import observation_of_sigmas
    from lagpair.model.linear import episode_reference

    rng = np.random.default_rng(5)
    for name in RICH:
        p = ControlParams(observation=name)

        def state_of(*seen, name=name, c=p.c):
            return observation_of_sigmas(name, *seen, c=c)

        tables = rng.integers(0, 15, (3, p.n_states))
        ev = evaluate(tables, p, n_flows=20, seed=2)
        G, Phi, Psi, theta = flow_maps(p, 20, 2, "validation")
        for v in range(20):
            for k in range(3):
                rl, re, *_ = episode_reference(G[v], Phi[v], Psi[v], theta[v], tables[k], RELATIVE, SWIMMERS,
                                               p.steps, p.flow.dt, p.f, p.c, p.lam_norm, p.T_max, state_of=state_of)
                assert ev.R_E[k, v] == pytest.approx(re, rel=1e-12, abs=1e-15)
                assert ev.R_lambda[k, v] == pytest.approx(rl, rel=1e-9, abs=1e-12)


@pytest.mark.parametrize("bad", ["Paper", "memory", "", 3, None])
def test_bad_observation_one_line(bad):
    for make in (lambda: ControlParams(observation=bad), lambda: StudyConfig(observation=bad)):
        with pytest.raises(ValueError) as err:
            make()
        msg = str(err.value)
        assert msg.startswith("observation") and "paper, fine, vorticity, prev_action, change" in msg
        assert "\n" not in msg


def test_evaluate_pair_model_needs_the_paper_observation():
    with pytest.raises(ValueError, match="^observation"):
        evaluate(np.zeros((1, 64), dtype=np.int64), ControlParams(observation="fine"), n_flows=2, model="pair")


def test_policies_must_match_the_observation():
    with pytest.raises(ValueError, match="64 actions"):
        evaluate(all_heuristics()[:1], ControlParams(observation="fine"), n_flows=2)


def test_gym_env_observation_option():
    gym = pytest.importorskip("gymnasium")
    from gymnasium.utils.env_checker import check_env

    from lagpair.envs.pair import ENV_ID, MO_ENV_ID, MOPairEnv

    rng = np.random.default_rng(9)
    for name in RICH:
        env = gym.make(MO_ENV_ID, observation=name, render_mode="ansi")
        p = env.unwrapped.params
        assert p.observation == name and env.observation_space == gym.spaces.Discrete(p.n_states)
        table = rng.integers(0, 15, p.n_states)
        want = evaluate(table, p, n_flows=3, seed=0)
        for i in range(3):
            s, _ = env.reset(options={"flow": i})
            total, done = np.zeros(2), False
            while not done:
                assert env.observation_space.contains(s)
                s, r, done, _, _ = env.step(int(table[s]))
                total += r
            assert total[0] == pytest.approx(want.R_lambda[0, i], rel=1e-12, abs=1e-12)
            assert total[1] == pytest.approx(want.R_E[0, i], rel=1e-12, abs=1e-15)
        assert name in env.render()
    scalar = gym.make(ENV_ID, beta=0.3, observation="prev_action")
    assert scalar.observation_space == gym.spaces.Discrete(240)
    with pytest.warns(UserWarning):
        check_env(MOPairEnv(observation="change"), skip_render_check=True)
    with pytest.raises(ValueError, match="^observation"):
        MOPairEnv(observation="bogus")


def test_study_with_a_rich_observation_saves_and_loads(tmp_path, tiny_study):
    from lagpair.study.result import Study

    cfg = StudyConfig(observation="change", betas=(0.0, 0.5), episodes=40, seeds=2, validate=300, jobs=1)
    st = tiny_study(cfg)
    assert st.policies.shape == (2, 2, 64) and st.best_Q.shape == (2, 64, 15)
    back = Study.load(st.save(tmp_path / "s.npz", timings=False))
    assert back.config.observation == "change" and np.array_equal(back.policies, st.policies)
    # the heuristics' moments are those of the paper's observation on the same flows
    paper = tiny_study(cfg.replace(observation="paper"))
    assert np.array_equal(st.test.heuristic_mean, paper.test.heuristic_mean)
    assert np.array_equal(st.selection.heuristic_M2, paper.selection.heuristic_M2)


def test_command_line_takes_the_observation():
    from lagpair.__main__ import build_parser

    parser = build_parser()
    for command in (["study", "--out", "x.npz"], ["learn"]):
        args = parser.parse_args(command + ["--observation", "vorticity"])
        assert args.observation == "vorticity"


@pytest.mark.parametrize("name", PRESENT)
def test_table_cells_tile_each_paper_cell(name):
    """Each state drawn inside its paper state's cell, the cells of one paper state disjoint and of one size."""
    from lagpair.extensions.observations import table_cells

    cells = table_cells(name)
    paper = paper_state(name)
    assert cells.shape == (cv.N_OBSERVATION_STATES[name], 3)
    col, row, size = cells.T
    np.testing.assert_array_equal(np.floor(row) * 4 + np.floor(col), paper)  # inside its paper cell
    assert np.all(col + size <= np.floor(col) + 1 + 1e-12) and np.all(row + size <= np.floor(row) + 1 + 1e-12)
    corners = {(c, r) for c, r, _ in cells}
    assert len(corners) == len(cells)  # no two states drawn in one place
    side = {"paper": 1.0, "prev_action": 0.25}.get(name, 0.5)
    assert np.all(size == side)


def test_state_labels_worked_by_hand():
    from lagpair.extensions.observations import observation_label, observation_of_sigmas

    # sigma_par = -3 (below -c: strong contraction; fine: in [-2c, -c)), sigma_perp = 1 (weak ACW; fine [0, c/2))
    assert observation_label("paper", int(observation_of_sigmas("paper", -3.0, 1.0))) == \
        "strong contraction, weak ACW"
    assert observation_label("fine", int(observation_of_sigmas("fine", -3.0, 1.0))) == \
        "sigma_par in [-2c, -c), sigma_perp in [0, c/2)"
    assert observation_label("fine", 0) == "sigma_par < -2c, sigma_perp < -2c"
    assert observation_label("fine", 63) == "sigma_par >= 2c, sigma_perp >= 2c"
    assert observation_label("vorticity", int(observation_of_sigmas("vorticity", -3.0, 1.0, omega=6.0))) == \
        "strong contraction, weak ACW, omega >= 2c"
    assert observation_label("prev_action", int(observation_of_sigmas("prev_action", -3.0, 1.0, prev_action=7))) \
        == "strong contraction, weak ACW, previous action 7"
    change = int(observation_of_sigmas("change", -3.0, 1.0, prev_par=-4.0, prev_perp=2.0))  # par rose, perp fell
    assert observation_label("change", change) == \
        "strong contraction, weak ACW, sigma_par rose, sigma_perp did not rise"
    for bad in (-1, 64, 1.5, True, "3"):
        with pytest.raises(ValueError, match=r"^state must be an integer in \[0, 63\]"):
            observation_label("fine", bad)


def test_policy_table_draws_every_state_of_a_rich_table():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    from lagpair.extensions.observations import counter_rotation
    from lagpair.plots.learning import COLOR_ACW_COUNTER, COLOR_CW_COUNTER, policy_table

    rng = np.random.default_rng(3)
    for name in RICH:
        table = rng.integers(0, 15, cv.N_OBSERVATION_STATES[name])
        fig = policy_table(table, observation=name)
        cells = [p for p in fig.axes[0].patches if isinstance(p, Rectangle)]
        assert len(cells) == table.size
        faces = [matplotlib.colors.to_hex(p.get_facecolor()) for p in cells]
        want = {1: COLOR_ACW_COUNTER, -1: COLOR_CW_COUNTER, 0: "#ffffff"}
        assert faces == [want[int(c)] for c in counter_rotation(table, name)]
        plt.close(fig)
        with pytest.raises(ValueError, match=rf"^policy: must be a table of {table.size} actions"):
            policy_table(table[:16], observation=name)


# -- "ahead": the paper's 16 states of the gradient at the end of the coming interval ------------------------------

def _random_G(rng, rows):
    return rng.standard_normal((rows, 4)) * 5.0


def test_ahead_worked_by_hand():
    # decision j = 0 of an episode with J = 2 intervals: G holds t_0, t_1, t_2 = T_max.  The present gradient
    # (row 0) is [[3, 1], [-2, -3]] (paper state 13 along (1, 0)), the one at t_1 (row 1) its negative:
    # sigma_par = -3 (level 0), sigma_perp = +2 (level 2): "ahead" state 2, not the present 13
    m = _model("ahead")
    G = _G((3.0, 1.0, -2.0, -3.0), (-3.0, -1.0, 2.0, 3.0), (0.0, 5.0, 1.0, 0.0))
    assert observe_model(_model("paper"), G, 0, 1.0, 0.0, 0, 1.0, 0.0) == 13
    assert first_observation(m, G, 1.0, 0.0) == 2
    # decision j = 1 reads row 2, G(T_max) = [[0, 5], [1, 0]] along (0, 1): sigma_par = G_11 = 0 (level 2),
    # sigma_perp = -G_01 = -5 (level 0): state 8
    assert observe_model(m, G, 1, 0.0, 1.0, 7, 1.0, 0.0) == 8
    # the state after the last decision (j = J = 2, never acted on) reads G(T_max) too, not past the end
    assert observe_model(m, G, 2, 0.0, 1.0, 7, 1.0, 0.0) == 8
    for j, want in ((0, 2), (1, 8), (2, 8)):
        R = (1.0, 0.0) if j == 0 else (0.0, 1.0)
        got = observation_of("ahead", G[j].reshape(2, 2), np.array(R), next_G=G[min(j + 1, 2)].reshape(2, 2))
        assert got == want, j
    with pytest.raises(ValueError, match="^next_G"):
        observation_of("ahead", G[0].reshape(2, 2), [1.0, 0.0])


def test_ahead_kernel_equals_numpy_reference_and_reads_only_inside_G():
    rng = np.random.default_rng(12)
    m = _model("ahead")
    n, J = 2000, 4
    G = rng.standard_normal((n, J + 1, 4)) * 5.0
    G[::10, 2, 0] = C  # on a cut
    R = rng.standard_normal((n, 2)) * 10.0 ** rng.uniform(-6, 6, (n, 1))
    for j in range(J + 1):
        # a copy of G cut to its J + 1 rows: reading beyond them would raise in numba's bounds-checked
        # Python fallback or read garbage; the kernel reads row min(j + 1, J)
        got = np.array([observe_model(m, G[i], j, R[i, 0], R[i, 1], 3, 1.0, 0.0) for i in range(n)])
        k = min(j + 1, J)
        want = observation_of("ahead", G[:, j].reshape(n, 2, 2), R, next_G=G[:, k].reshape(n, 2, 2))
        assert np.array_equal(got, want), j
        # the paper's state of row k along the same R: the same partition, of the coming gradient
        paper = np.array([observe(G[i], k, R[i, 0], R[i, 1], C) for i in range(n)])
        assert np.array_equal(got, paper), j


def test_ahead_has_no_paper_state_and_lifts_only_constant_tables():
    from lagpair.extensions.observations import counter_rotation, observation_label, table_cells

    with pytest.raises(ValueError, match="^observation: must be a model of the present flow") as err:
        paper_state("ahead")
    assert "'ahead'" in str(err.value) and "\n" not in str(err.value)
    H = all_heuristics()
    constant = H[np.flatnonzero((H == H[:, :1]).all(axis=1))]
    assert len(constant) == 3 and np.array_equal(lift(constant, "ahead"), constant)
    with pytest.raises(ValueError, match="^observation: must be a model of the present flow"):
        lift(H[:5], "ahead")
    assert np.array_equal(table_cells("ahead"), table_cells("paper"))
    table = np.random.default_rng(1).integers(0, 15, 16)
    assert np.array_equal(counter_rotation(table, "ahead"), counter_rotation(table, "paper"))
    assert observation_label("ahead", 13) == "strong expansion, weak CW at the end of the coming interval"


@pytest.mark.parametrize("tau, episodes", [(0.3, 40), (0.4, 30), (2.0, 270)])
def test_ahead_learning_kernel_equals_reference(tau, episodes):
    # tau = 0.4: a truncated last interval; 270 episodes cross a block boundary (BLOCK = 256)
    p = ControlParams(tau=tau, observation="ahead")
    kernel = learn([0.0, 0.3], p, episodes=episodes, seed=5, run=2)
    ref = learn_reference([0.0, 0.3], p, episodes=episodes, seed=5, run=2)
    for field in ("Q", "visits", "R_lambda", "R_E"):
        assert np.array_equal(getattr(kernel, field), getattr(ref, field)), field


def test_ahead_evaluation_against_the_numpy_episode():
    # the paper's episode (its 16 states) on the gradient shifted by one interval, row j + 1 at decision j:
    # exactly what "ahead" sees, the dynamics (Phi, Psi) unchanged
    from lagpair.model.actions import RELATIVE, SWIMMERS
    from lagpair.model.linear import episode_reference

    rng = np.random.default_rng(6)
    for tau in (0.5, 0.4):
        p = ControlParams(tau=tau, observation="ahead")
        tables = rng.integers(0, 15, (3, 16))
        ev = evaluate(tables, p, n_flows=20, seed=2)
        G, Phi, Psi, theta = flow_maps(p, 20, 2, "validation")
        coming = np.concatenate([G[:, 1:], G[:, -1:]], axis=1)
        for v in range(20):
            for k in range(3):
                rl, re, *_ = episode_reference(coming[v], Phi[v], Psi[v], theta[v], tables[k], RELATIVE, SWIMMERS,
                                               p.steps, p.flow.dt, p.f, p.c, p.lam_norm, p.T_max)
                assert ev.R_E[k, v] == pytest.approx(re, rel=1e-12, abs=1e-15)
                assert ev.R_lambda[k, v] == pytest.approx(rl, rel=1e-9, abs=1e-12)


def test_ahead_validation_pairs_the_heuristics_of_the_paper_observation():
    paper = validate_policies(all_heuristics()[:2], ControlParams(), n_flows=300, seed=1)
    table = np.random.default_rng(0).integers(0, 15, (2, 16))
    m = validate_policies(np.vstack([all_heuristics()[[0, 2]], table]), ControlParams(observation="ahead"),
                          n_flows=300, seed=1)
    assert np.array_equal(m.y.mean, paper.y.mean) and np.array_equal(m.y.M2, paper.y.M2)
    # passive and naive do not read the state: the same under "ahead"
    assert np.array_equal(m.x.mean[0], paper.x.mean[0])
    want = evaluate(table, ControlParams(observation="ahead"), n_flows=300, seed=1)
    np.testing.assert_allclose(m.x.mean[2:, 0], want.R_lambda.mean(axis=1), rtol=1e-12)
