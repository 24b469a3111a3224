"""The controlled pair as Gymnasium environments: the multi-objective one, its scalarization, a small learner.

Needs the optional extra ``gym`` (``pip install lagpair[gym]``); the extra ``mo``
adds MO-Gymnasium, which nothing here needs but its users do.  One environment:

* :class:`MOPairEnv` (``"lagpair/MOPair-v0"``), after MO-Gymnasium's conventions
  (``deep_sea_treasure.py``): the reward *is* the vector (r_lambda, r_E) of
  Eqs. (rlambda), (rE), with ``reward_space`` and ``reward_dim = 2``, so that
  ``mo_gymnasium.make("lagpair/MOPair-v0")`` and its wrappers (``LinearReward``,
  ``MORecordEpisodeStatistics``, ...) apply as to any of theirs;
  ``reset(options={"flow": i})`` replays flow i of a named stream, the very flow
  that :func:`lagpair.control.evaluation.evaluate` sees;
* :class:`PairEnv` (``"lagpair/Pair-v0"``), the scalar environment of r_tot
  (Eq. rtot): a thin wrapper around that same :class:`MOPairEnv` (not a second
  implementation), which computes what ``mo_gymnasium.wrappers.LinearReward``
  with weights (1, beta) computes, bit for bit, and needs no MO-Gymnasium;
* :func:`linear_q_learning`, scalarized epsilon-greedy tabular Q-learning written
  against the multi-objective interface alone, so that any table it learns can
  be validated by the package (:func:`lagpair.control.evaluation.evaluate`).

Both environments follow the ecosystem's conventions: ``render_mode`` None or
"ansi" (one text line of the state, the last action and the last rewards);
``observation_form`` "discrete" (default, the state index) or "box" (the same
state as two integers in a ``Box``, the form of MO-Gymnasium's own tabular
environments that morl-baselines' tabular learners read: :data:`BOX_SHAPES`);
``env.spec.make(...)`` remakes an environment that ``gymnasium.make`` made;
``gymnasium.make_vec(..., vectorization_mode="sync")`` and MO-Gymnasium's
``MOSyncVectorEnv`` run them side by side (``tests/test_gym.py``); and
``MOPairEnv.pareto_front(gamma=1.0)``, as MO-Gymnasium's environments offer it,
gives the *approximate* front of the committed paper-scale results
(:func:`approximate_front`).

Importing this module registers both ids with Gymnasium's registry, which is
the registry ``mo_gymnasium.make`` reads.
"""
from __future__ import annotations

import numbers
from dataclasses import fields
from pathlib import Path

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from lagpair.conventions import COMING_OBSERVATIONS, FIRST_PREV_ACTION
from lagpair.model.actions import N_ACTIONS, action_label
from lagpair.model.linear import allocate_realizations, decision, realize, rescale
from lagpair.model.params import ControlParams, check_params
from lagpair.model.rewards import energy_reward, separation_reward, swim_time
from lagpair.model.sampling import BLOCK, STREAMS, block_generator, draw_normals
from lagpair.control.pareto import nondominated
from lagpair.extensions.observations import OBSERVERS, paper_state
from lagpair.model.states import N_LEVELS, state_label
from lagpair._runtime.checks import check_beta, check_choice, check_in_range, check_int, check_seed, fail

__all__ = ["MOPairEnv", "PairEnv", "linear_q_learning", "scalarize", "approximate_front", "MO_ENV_ID", "ENV_ID",
           "FLOW_LIMIT", "REWARD_DIM", "RENDER_MODES", "OBSERVATION_FORMS", "BOX_SHAPES"]

#: The objectives, in the order of the reward vector and of the whole package: (r_lambda, r_E).
REWARD_DIM = 2

#: Flow indices of ``reset(options={"flow": i})`` are 0 <= i < FLOW_LIMIT.  The block
#: index i // BLOCK is one 32-bit word of the SeedSequence spawn key
#: (``sampling.block_generator``); no study of the package comes near 2**32 flows.
FLOW_LIMIT = BLOCK * 2**32

#: The keys ``reset`` understands in ``options``.
RESET_OPTIONS = ("flow", "stream", "seed")

#: ``render_mode`` None (no rendering) or "ansi": :meth:`MOPairEnv.render` returns one line of text.
RENDER_MODES = ("ansi",)

#: ``observation_form``: "discrete", the state index s in ``Discrete(S)`` (the package's own form), or "box", the
#: same state as the int32 vector (i, k) with s = i * n_k + k, in ``Box(0, (n_i - 1, n_k - 1), (2,), int32)``:
#: the form of MO-Gymnasium's tabular environments (deep-sea-treasure gives its position so), which
#: morl-baselines' tabular learners read with ``tuple(obs)`` (a dictionary key) or
#: ``np.ravel_multi_index(obs, high - low + 1)`` (which gives s back).
OBSERVATION_FORMS = ("discrete", "box")

#: (n_i, n_k) of the "box" form for each observation model (``conventions.OBSERVATIONS``), the two factors of its
#: state index in ``conventions.OBSERVATION``: "paper" (sigma_par level, sigma_perp level), "fine" the same at 8
#: levels, "vorticity" (paper state, level of omega), "prev_action" (paper state, previous action), "change"
#: (paper state, 2 [sigma_par rose] + [sigma_perp rose]), "ahead" (sigma_par level, sigma_perp level of the gradient
#: at the end of the coming interval).  Two coordinates for every model, as Pareto Q-learning of morl-baselines
#: takes the shape of the first two only.
BOX_SHAPES = {"paper": (4, 4), "fine": (8, 8), "vorticity": (16, 4), "prev_action": (16, N_ACTIONS), "change": (16, 4),
              "ahead": (4, 4)}



def _check_render_mode(render_mode):
    """``render_mode`` if it is None or one of :data:`RENDER_MODES`, else the one-line ValueError naming it."""
    if render_mode is not None and (not isinstance(render_mode, str) or render_mode not in RENDER_MODES):
        fail("render_mode", "must be None or 'ansi' (a text line of the state, the last action and rewards)",
             render_mode)
    return render_mode


def _check_observation_form(observation_form) -> str:
    """``observation_form`` if it is one of :data:`OBSERVATION_FORMS`, else the one-line ValueError naming it."""
    if not isinstance(observation_form, str) or observation_form not in OBSERVATION_FORMS:
        fail("observation_form", "must be 'discrete' (the state index, Discrete(S)) or 'box' (the state as two "
                                 "integers, Box of shape (2,), int32)", observation_form)
    return observation_form


def _check_gamma(gamma) -> float:
    """The discount of ``pareto_front``: only 1, the paper's undiscounted return."""
    if isinstance(gamma, bool) or not isinstance(gamma, (numbers.Real, np.floating, np.integer)) or gamma != 1:
        fail("gamma", "must be 1 (the paper's returns are undiscounted sums over the episode; no discounted "
                      "front was computed)", gamma)
    return 1.0


def approximate_front(params: ControlParams, folder=None) -> list[np.ndarray]:
    """The approximate Pareto front of (R_lambda, R_E) at ``params.tau``, from the committed paper-scale results.

    **Approximate**: the non-dominated points among the policies that were
    computed, not the front of all 15**16 tables.  The candidates are the 81
    heuristics (``heuristics.npz``, :class:`lagpair.study.reproduce.HeuristicMoments`)
    and, when a MORL study at this tau exists (``morl_tau<tau>.npz``,
    :class:`lagpair.study.result.Study`: the taus of ``reproduce.TAU_GRID``), the
    greedy policy of every learning run at every beta (100 runs x 12 betas at
    paper scale).  Each point is a mean over the study's **test** flows (100,000
    at paper scale; standard errors about 0.003 in R_lambda), so the front of
    these noisy means sits slightly above the true front of the same policies
    (the maximum of noisy estimates); :mod:`lagpair.control.pareto` decides dominance
    (both objectives maximized, copies kept once).

    ``folder`` holds the files (default :data:`PAPER_DATA`); ``params`` must be
    the configuration the files were made with (the paper's), its tau one of the
    heuristics file's.  Returns the points as float64 arrays (R_lambda, R_E), from
    the least swimming (R_E nearest 0) to the most, a list as MO-Gymnasium's
    ``pareto_front`` returns.  Every refusal is one ValueError line.
    """
    from lagpair.study.result import Study  # the package's loaders, imported only when a front is asked for
    from lagpair.study.reproduce import PAPER_DATA, HeuristicMoments, study_path

    params = check_params(params)
    folder = PAPER_DATA if folder is None else Path(folder)
    heuristics = folder / "heuristics.npz"
    if not heuristics.is_file():
        fail("folder", "must hold the paper-scale results (heuristics.npz, morl_tau<tau>.npz) of `python -m "
                       "lagpair reproduce --scale paper`: book/data/paper/ of the source tree, which an installed "
                       "package does not include", str(folder))
    moments = HeuristicMoments.load(heuristics)
    if not np.isclose(moments.taus, params.tau, rtol=1e-12, atol=0).any():
        fail("tau", f"must be one of {', '.join(f'{t:g}' for t in moments.taus)} (the taus of the paper-scale "
                    f"results in {str(folder)!r})", params.tau)
    _check_same_params(params, moments.config.replace(tau=params.tau).params(), heuristics)
    points = [moments.moments(params.tau, "test").mean]
    path = study_path(folder, params.tau)
    if path.is_file():
        study = Study.load(path)
        _check_same_params(params, study.params, path)
        points.append(study.test.mean.reshape(-1, 2))
    points = np.vstack(points)
    front = np.unique(points[nondominated(points)], axis=0)
    front = front[np.argsort(-front[:, 1], kind="stable")]
    return [np.array(p, dtype=np.float64) for p in front]


def _check_same_params(params: ControlParams, made_with: ControlParams, path) -> None:
    """Refuse, naming the fields, an environment whose parameters are not those of the file at ``path``."""
    differ = [f.name for f in fields(ControlParams) if getattr(params, f.name) != getattr(made_with, f.name)]
    if differ:
        fail("params", f"must be those of {str(path)!r} to use its front (differing: {', '.join(differ)})", params)


def _skip_to(rng, model, re, count) -> None:
    """Consume the random numbers of the next ``count`` realizations of ``rng``, without building them.

    :func:`lagpair.model.linear.realize` takes a realization's random numbers with
    ``sampling.draw_normals`` and nothing else from ``rng``, so after this call
    ``realize(rng, model, re, 1)`` gives realization ``count`` of the block, the
    one ``evaluate`` sees (at a third of the cost of realizing and discarding them).
    """
    scratch = re.amps[0]
    for _ in range(count):
        draw_normals(rng, model.L, scratch)


class MOPairEnv(gym.Env):
    r"""The Lagrangian pair of the paper with the two objectives as a vector reward.

    ## Description

    Two active particles in the random Ornstein-Uhlenbeck flow of Eq.
    (streamfunction) try to stay together (objective lambda) while swimming as
    little as possible (objective E).  In the exact linear model
    (:mod:`lagpair.model.linear`, infinitesimal initial separation) one episode is one
    flow realization: a random place, orientation and OU history, with decisions
    at t_j = j tau up to T_max (when tau does not divide T_max, the last interval
    is shortened: ``conventions.LAST_INTERVAL``).  Paper Sec. 2.

    ## Action Space

    ``Discrete(15)``: the 15 joint actions of Fig. 1 (:mod:`lagpair.model.actions`),
    0 the passive pair; each agent swims along or across the separation, or not.

    ## Observation Space

    ``Discrete(16)``: the state at the decision time, sigma_par and sigma_perp of
    Eqs. (long_vel), (perp_vel) each cut into 4 levels at (-c, 0, c)
    (:mod:`lagpair.model.states`, ``conventions.STATE_THRESHOLDS``).  With the argument
    ``observation`` (or ``params.observation``) another observation model of
    ``conventions.OBSERVATION``: ``Discrete(S)``, S its states ("fine" 64,
    "vorticity" 64, "prev_action" 240, "change" 64), the state the package's
    learner and evaluation see (``extensions.observations.OBSERVERS``).

    With ``observation_form="box"`` the same state s as two integers (i, k),
    s = i n_k + k, an int32 vector in ``Box(0, (n_i - 1, n_k - 1), (2,))``,
    (n_i, n_k) = :data:`BOX_SHAPES` [observation]: for "paper" the levels of
    sigma_par and sigma_perp, ``Box`` of high (3, 3).  This is the form of
    MO-Gymnasium's tabular environments: ``tuple(obs)`` is a dictionary key and
    ``np.ravel_multi_index(obs, space.high - space.low + 1)`` is s again.

    ## Rewards

    The reward of a step is the ``float64`` vector (r_lambda, r_E) of the
    interval just ended (``reward_dim = 2``):

    * r_lambda = -ln[dX(t_{j+1}) / dX(t_j)] / T_max, Eq. (rlambda); summed over an
      episode it is R_lambda = -ln[dX(T_max) / dX(0)] / T_max, Eq. (totalRlambda);
    * r_E = -lambda tau_j N_a / T_max, Eq. (rE), N_a in {0, 1, 2} agents swimming
      for tau_j.

    ``reward_space`` is ``Box(low=(-inf, -2 lambda max_j tau_j / T_max), high=(inf, 0))``:
    r_E is bounded exactly, r_lambda is not (the OU amplitudes are Gaussian, so a
    separation can grow or shrink by any factor in an interval, however rarely).
    The scalar reward of the paper, r_tot = r_lambda + beta r_E (Eq. rtot), is the
    weighting (1, beta): ``mo_gymnasium.wrappers.LinearReward(env, np.array([1, beta]))``
    or :class:`PairEnv`.

    ## Starting State

    The pair's separation points along (cos theta, sin theta), theta uniform,
    at a uniform random place of a fresh stationary flow realization
    (``sampling.draw_realization``); the observation is its state at t_0 = 0.

    ## Episode End

    ``terminated`` is True after the last decision, at T_max (19 decisions at
    tau = 0.3, T_max = 5.5): a true end of the task, after which the paper gives
    no reward.  ``truncated`` is always False.

    ## Arguments

    ``tau`` the decision time (it replaces ``params.tau`` unless None; default
    0.3); ``params`` a :class:`~lagpair.model.params.ControlParams` (the paper's values
    by default); ``flow_seed`` the seed of the package's flow streams that
    ``reset(options={"flow": i})`` replays (default 0, the seed of
    ``evaluate``'s default); ``render_mode`` None (default) or "ansi";
    ``observation`` the observation model (it replaces ``params.observation``
    unless None): ``gymnasium.make("lagpair/MOPair-v0", observation="fine")``;
    ``observation_form`` "discrete" (default) or "box" (Observation Space above).

    ## Rendering

    With ``render_mode="ansi"``, :meth:`render` returns one line of text: the
    time and decision, the state (its index and the levels 0-3 of sigma_par and
    sigma_perp, with their names), the last joint action (index and name) and
    the last rewards r_lambda, r_E; with None it returns None (and warns, as
    Gymnasium's environments do).  ``gymnasium.make(..., render_mode="ansi_list")``
    collects the lines (Gymnasium's ``RenderCollection``).

    ## Pareto front

    :meth:`pareto_front` ``(gamma=1.0)``: the approximate front of the committed
    paper-scale results at this tau (:func:`approximate_front`).

    ## Seeding

    ``reset(seed=s)`` seeds Gymnasium's ``np_random`` and, without options, the
    episode's flow is drawn from it, so a seeded reset reproduces the episode;
    these flows are *not* the package's.  ``reset(options={"flow": i})`` replays
    flow i (0 <= i < ``FLOW_LIMIT``) of the package's ``"stream"`` (default
    ``"validation"``; one of ``sampling.STREAMS``) for the seed ``"seed"``
    (default ``flow_seed``): the realization that
    ``evaluate(..., seed=seed, stream=stream)`` uses as its flow i, whatever was
    reset before.  The summed vector rewards of a table on that flow are then
    ``evaluate``'s (R_lambda, R_E) to round-off (the episode sums per-decision
    logarithms, ``evaluate`` takes the logarithm of the final length).
    ``step`` and replays never touch ``np_random``.
    """

    # render_fps: Gymnasium asks every rendering environment for one; a text line per decision has no clock
    metadata = {"render_modes": list(RENDER_MODES), "render_fps": 4}

    def __init__(self, tau: float | None = 0.3, params: ControlParams | None = None, flow_seed: int = 0,
                 render_mode: str | None = None, observation: str | None = None,
                 observation_form: str = "discrete"):
        super().__init__()
        self.render_mode = _check_render_mode(render_mode)
        self.observation_form = _check_observation_form(observation_form)
        params = check_params(params)
        params = params if tau is None else params.replace(tau=tau)
        self.params = params if observation is None else params.replace(observation=observation)
        self.flow_seed = check_seed("flow_seed", flow_seed)
        if observation_form == "box":
            self._box_shape = BOX_SHAPES[self.params.observation]
            high = np.array(self._box_shape, dtype=np.int32) - 1
            self.observation_space = spaces.Box(low=np.zeros(2, dtype=np.int32), high=high, dtype=np.int32)
        else:
            self._box_shape = None
            self.observation_space = spaces.Discrete(self.params.n_states)
        # the paper state each state determines; "ahead" determines none (its levels are the coming gradient's)
        self._paper_state = (None if self.params.observation in COMING_OBSERVATIONS
                             else paper_state(self.params.observation))
        self._observe = OBSERVERS[self.params.observation]  # the kernel of the observation model
        self.action_space = spaces.Discrete(N_ACTIONS)
        self._model = m = self.params.model()
        # r_E is least with both agents swimming through the longest interval (the same formula as in step)
        r_E_min = float(energy_reward(swim_time(int(m.steps.max()), 2, m.dt), m.lam_norm, m.T_max))
        self.reward_space = spaces.Box(low=np.array([-np.inf, r_E_min]), high=np.array([np.inf, 0.0]),
                                       dtype=np.float64)
        self.reward_dim = REWARD_DIM
        self._flow = allocate_realizations(m, lanes=1)
        self._j = self.n_decisions  # no episode yet
        self._replay = None
        self._state = None
        self._last = None  # (action, reward vector) of the last step, for render

    @property
    def n_decisions(self) -> int:
        """Decisions per episode (19 at tau = 0.3, T_max = 5.5)."""
        return int(self._model.steps.size)

    def _observation(self):
        """The state in this environment's form: its index, or the int32 vector (i, k) of its index i n_k + k."""
        if self._box_shape is None:
            return self._state
        return np.array(divmod(self._state, self._box_shape[1]), dtype=np.int32)

    def _replay_options(self, options: dict):
        """(seed, stream, flow) of ``options``, each checked; a ValueError names the bad one."""
        if not isinstance(options, dict):
            raise ValueError(f"options must be a dict with the keys {', '.join(RESET_OPTIONS)}, got {options!r}")
        unknown = sorted(set(options) - set(RESET_OPTIONS), key=str)
        if unknown:
            raise ValueError(f"options: unknown key {unknown[0]!r}; reset understands {', '.join(RESET_OPTIONS)}")
        if "flow" not in options:
            raise ValueError('options: "stream" and "seed" choose the stream of a replayed flow; give "flow" too')
        flow = check_int('options["flow"]', options["flow"], 0, FLOW_LIMIT - 1)
        stream = options.get("stream", "validation")
        check_choice('options["stream"]', stream, tuple(STREAMS))
        seed = check_seed('options["seed"]', options.get("seed", self.flow_seed))
        return seed, stream, flow

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        m = self._model
        if options:
            flow_seed, stream, flow = self._replay_options(options)
            rng = block_generator(flow_seed, stream, flow // BLOCK)
            _skip_to(rng, m, self._flow, flow % BLOCK)
            realize(rng, m, self._flow, 1)
            self._replay = {"flow": flow, "stream": stream, "seed": flow_seed}
        else:
            # one realization drawn from np_random and reduced to its maps (lagpair.model.linear.realize)
            realize(self.np_random, m, self._flow, 1)
            self._replay = None
        theta = self._flow.theta[0]
        self._rx, self._ry = float(np.cos(theta)), float(np.sin(theta))
        self._state = int(self._observe(m, self._flow.G[0], 0, self._rx, self._ry, FIRST_PREV_ACTION, self._rx, self._ry))
        self._j = 0
        self._last = None
        return self._observation(), self._info()

    def _info(self) -> dict:
        m = self._model
        info = {"t": float(m.steps[: self._j].sum() * m.dt), "decision": self._j}
        if self._replay is not None:
            info.update(self._replay)
        return info

    def step(self, action):
        if self._j >= self.n_decisions:
            raise RuntimeError("the episode has ended (T_max reached): call reset()")
        if not self.action_space.contains(action):
            raise ValueError(f"action must be an integer in [0, {N_ACTIONS - 1}], got {action!r}")
        a = int(action)
        j = self._j
        m = self._model
        f = self._flow
        _, rx, ry, growth = decision(m, f.G[0], f.Phi[0], f.Psi[0], j, self._rx, self._ry, a)
        s = self._observe(m, f.G[0], j + 1, rx, ry, a, self._rx, self._ry)
        self._rx, self._ry, _ = rescale(rx, ry)
        reward = np.array([separation_reward(growth, m.T_max), m.energy[j, a]], dtype=np.float64)
        self._j += 1
        self._state = int(s)
        self._last = (a, reward.copy())
        return self._observation(), reward, self._j == self.n_decisions, False, self._info()

    def render(self) -> str | None:
        """One line of text with ``render_mode="ansi"`` (see Rendering above), None without a render mode."""
        if self.render_mode is None:
            gym.logger.warn('calling render() without a render mode: make the environment with render_mode="ansi"')
            return None
        m = self._model
        head = f"tau = {self.params.tau:g}"
        if self._state is None:
            return f"{head}: no episode yet (call reset)"
        t = float(m.steps[: self._j].sum() * m.dt)
        coming = self._paper_state is None  # "ahead": the levels of the gradient at the end of the coming interval
        paper = int(self._state if coming else self._paper_state[self._state])
        par, perp = divmod(paper, N_LEVELS)
        rich = "" if self.params.observation == "paper" else f"{self.params.observation} "
        seen = "coming " if coming else "" if not rich else f"paper state {paper}: "
        text = (f"{head}, t = {t:.2f} of {m.T_max:g} (decision {self._j} of {self.n_decisions}): "
                f"{rich}state {self._state} ({seen}sigma_par level {par}, sigma_perp level {perp}: "
                f"{state_label(paper)})")
        if self._last is None:
            return text + "; no action yet"
        a, reward = self._last
        r_lambda, r_E = reward + 0.0  # + 0.0 turns the passive pair's r_E = -0.0 into 0 (no "-0" printed)
        return f"{text}; last action {a} ({action_label(a)}): r_lambda = {r_lambda:+.6g}, r_E = {r_E:+.6g}"

    def pareto_front(self, gamma: float = 1.0, folder=None) -> list[np.ndarray]:
        """The **approximate** Pareto front of (R_lambda, R_E) at this tau, as MO-Gymnasium's environments offer it.

        From the committed paper-scale results (the heuristics and, at the taus
        of the MORL grid, every learned policy; :func:`approximate_front` says in
        what sense it is approximate).  ``gamma`` must be 1: the paper's returns
        are undiscounted.  ``folder``: where the results are (default
        ``book/data/paper/`` of the source tree, :data:`PAPER_DATA`).
        """
        _check_gamma(gamma)
        return approximate_front(self.params, folder)


def _check_weights(weights, reward_dim: int = REWARD_DIM) -> np.ndarray:
    """``weights`` as a finite float64 vector of length ``reward_dim``, else ValueError naming it."""
    try:
        w = np.asarray(weights, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"weights must be a vector of {reward_dim} numbers (for r_lambda, r_E), got {weights!r}") from None
    if w.shape != (reward_dim,):
        raise ValueError(f"weights must be a vector of {reward_dim} numbers (for r_lambda, r_E), got shape {w.shape}")
    if not np.all(np.isfinite(w)):
        raise ValueError(f"weights must be finite, got {weights!r}")
    return w


def scalarize(vector_reward, weights: np.ndarray) -> float:
    """The weighted sum of the objectives, Eq. (rtot) for weights (1, beta), as MO-Gymnasium forms it.

    ``np.dot``, exactly as ``mo_gymnasium.wrappers.LinearReward``: the scalar
    environment must give that wrapper's numbers bit for bit.  NumPy's dot calls
    BLAS, which may fuse the multiply-add, so the result can differ from
    ``rewards.total_reward`` (two roundings) in the last bit (1 ulp, measured in
    ``tests/test_gym.py``); ``Evaluation.R_tot`` uses ``total_reward``.
    """
    return float(np.dot(vector_reward, weights))


class PairEnv(gym.Wrapper):
    """The scalar pair environment of r_tot = r_lambda + beta r_E (Eq. rtot): :class:`MOPairEnv`, weighted (1, beta).

    ``beta`` >= 0; ``tau``, ``params``, ``flow_seed``, ``observation``, ``observation_form`` as for
    :class:`MOPairEnv` (which see for the spaces, episode, seeding and the ``reset`` options).  The
    reward is ``np.dot(vector, (1, beta))``, what
    ``mo_gymnasium.wrappers.LinearReward`` returns for the same weights, and
    ``info["vector_reward"]`` the vector (r_lambda, r_E), ``info["reward_weights"]``
    the weights, as that wrapper's.  MO-Gymnasium need not be installed.
    ``render_mode`` None or "ansi": the line of :meth:`MOPairEnv.render`, with the
    last r_tot and beta.

    A wrapper in code, not in the spec: it makes its own :class:`MOPairEnv` (it
    wraps no given environment), so it is the entry point of ``"lagpair/Pair-v0"``
    and :attr:`spec` is the one ``gymnasium.make`` gave that inner environment
    (entry point ``PairEnv`` and its arguments), with no additional wrapper, and
    None for an environment not made by ``gymnasium.make``.
    """

    metadata = MOPairEnv.metadata  # at class level too, where gymnasium.make reads the render modes

    def __init__(self, beta: float = 0.0, tau: float | None = 0.3, params: ControlParams | None = None,
                 flow_seed: int = 0, render_mode: str | None = None, observation: str | None = None,
                 observation_form: str = "discrete"):
        super().__init__(MOPairEnv(tau=tau, params=params, flow_seed=flow_seed, render_mode=render_mode,
                                   observation=observation, observation_form=observation_form))
        self.beta = check_beta("beta", beta)
        self.weights = np.array([1.0, self.beta])
        self._last_reward = None

    @property
    def spec(self):
        """The inner environment's spec, which ``gymnasium.make`` sets to this entry point and its arguments.

        Not Gymnasium's wrapper spec (the inner spec plus this class as an
        additional wrapper): the entry point and the wrapper would both be
        PairEnv, ``spec.make`` would make PairEnv and then compare its
        arguments with the recorded wrapper's (a ``render_mode`` remade with
        another mode no longer matched: ValueError), and a wrapper spec is
        re-applied to an existing environment, which PairEnv does not take.
        """
        return self.env.spec

    @property
    def params(self) -> ControlParams:
        return self.env.unwrapped.params

    @property
    def n_decisions(self) -> int:
        return self.env.unwrapped.n_decisions

    def step(self, action):
        observation, vector_reward, terminated, truncated, info = self.env.step(action)
        info["vector_reward"] = vector_reward
        info["reward_weights"] = self.weights.copy()  # new data each step (check_env: infos must not share objects)
        self._last_reward = scalarize(vector_reward, self.weights)
        return observation, self._last_reward, terminated, truncated, info

    def reset(self, *, seed=None, options=None):
        self._last_reward = None
        return self.env.reset(seed=seed, options=options)

    def render(self) -> str | None:
        """The line of :meth:`MOPairEnv.render` and, after a step, the last r_tot at this beta (Eq. rtot)."""
        text = self.env.render()
        if text is None or self._last_reward is None:
            return text
        return f"{text}, r_tot = {self._last_reward:+.6g} (beta = {self.beta:g})"


def linear_q_learning(env: gym.Env, weights, episodes: int, seed: int = 0, alpha: float = 0.05,
                      epsilon: float = 0.1, Q0: float = -1.0) -> np.ndarray:
    """The greedy table (S,) (S = ``env.observation_space.n``) of tabular Q-learning on the scalarized rewards of a multi-objective ``env``.

    Uses only the MO-Gymnasium interface: ``env.reset(seed=...)``, ``env.step``
    returning the vector reward, ``env.unwrapped.reward_dim``, Discrete spaces
    (``observation_form="discrete"``; any other space is refused, naming ``env``).
    Each step's target is weights . r (:func:`scalarize`, Eq. rtot for weights (1, beta)) plus, before
    the end, max_a Q(s', a) (undiscounted, as Appendix A); constant ``alpha`` and
    ``epsilon`` (not the paper's schedules: this is a reference learner for
    external libraries, :mod:`lagpair.control.learning` is the paper's).  Episode k is
    ``reset(seed=seed + k)``; exploration uses ``default_rng(seed)``.  Ties in the
    greedy choice go to the lowest action (NumPy's argmax), as in the package.
    ``Q0``, the initial value of every Q(s, a), is -1 by default: between the
    returns of the passive (-1.42) and the naive pair (-0.60) at beta = 0, it
    learns faster than an optimistic start in short runs (3000 episodes at
    beta = 0: R_tot = -0.67 against -1.17 from Q0 = 0, on 2000 validation flows).
    """
    if not (isinstance(env.observation_space, spaces.Discrete) and isinstance(env.action_space, spaces.Discrete)):
        fail("env", "must have Discrete observation and action spaces (observation_form='discrete')",
             env.observation_space)
    w = _check_weights(weights, env.unwrapped.reward_dim)
    episodes = check_int("episodes", episodes, 1)
    seed = check_seed("seed", seed)
    alpha = check_in_range("alpha", alpha, 0.0, 1.0, low_open=True)
    epsilon = check_in_range("epsilon", epsilon, 0.0, 1.0)
    n_actions = env.action_space.n
    q_value = np.full((env.observation_space.n, n_actions), float(Q0))
    rng = np.random.default_rng(seed)
    for episode in range(episodes):
        state, _ = env.reset(seed=seed + episode)
        done = False
        while not done:
            explore = rng.random() < epsilon
            action = int(rng.integers(n_actions)) if explore else int(np.argmax(q_value[state]))
            next_state, vector_reward, terminated, truncated, _ = env.step(action)
            # no bootstrap after the end of the task (T_max): the paper gives no reward after it
            target = scalarize(vector_reward, w) + (0.0 if terminated else q_value[next_state].max())
            q_value[state, action] += alpha * (target - q_value[state, action])
            state, done = next_state, terminated or truncated
    return np.argmax(q_value, axis=1).astype(np.int64)


#: Gymnasium ids, registered on import: ``gymnasium.make("lagpair/Pair-v0", beta=0.3)``,
#: ``mo_gymnasium.make("lagpair/MOPair-v0", tau=0.3)``.
ENV_ID = "lagpair/Pair-v0"
MO_ENV_ID = "lagpair/MOPair-v0"
if ENV_ID not in gym.registry:
    gym.register(id=ENV_ID, entry_point="lagpair.envs.pair:PairEnv")
if MO_ENV_ID not in gym.registry:
    # without Gymnasium's passive checker, whose single-objective rules warn at every vector reward: the
    # convention of mo_gymnasium.make (disable_env_checker=True), so gymnasium.make agrees with it
    gym.register(id=MO_ENV_ID, entry_point="lagpair.envs.pair:MOPairEnv", disable_env_checker=True)
