"""Every choice the paper leaves open, written once, with the reason.

The book (chapter 3, "Where the paper is silent") shows how much each choice
moves the results.  Code everywhere imports these names; nothing else in the
package hard-codes them.

Paper values
------------
DT = 0.01            time step (Sec. 4.2: "tau = 0.01 = dt").
L_FLOW, TAU_F, U_RMS = 1, 1, 1
                     the flow's period, correlation time and rms velocity (Sec. 2.4).
TAU = 0.3            the decision time of the paper's main results (Sec. 4).
T_MAX = 5.5          episode horizon (Sec. 3).
F_SWIM = 0.7         swimming rate f of Eq. (velocity) (Sec. 4).
C_STATE = 2.8        discretization constant c of the 16 states (Sec. 2.2).
LAMBDA_NORM = 1.4    the lambda in r_E of Eq. (rE): the paper's measured Lyapunov
                     exponent, used as a fixed normalization constant.
SCHEDULE_EXPONENT = 0.8
                     the exponent gamma = 4/5 of the learning-rate and exploration
                     schedules, Eqs. (alpha) and (eps) (Appendix A).

Our choices where the paper is silent
-------------------------------------
STATE_THRESHOLDS     Fig. 2 (the state definition) is missing from the source.
                     Each of sigma_par, sigma_perp is cut at (-c, 0, +c) into
                     4 levels: level 0 is sigma < -c (strong contraction /
                     strong clockwise rotation), 1 is -c <= sigma < 0, 2 is
                     0 <= sigma < c, 3 is sigma >= c.  Reason: the caption says
                     the levels tell "closer or farther" and "CW or ACW", which
                     needs a cut at 0; a single constant c then gives the
                     symmetric cuts +-c.  State index = 4 * level_par + level_perp.
OBSERVATION          what the agents see at a decision (``ControlParams.observation``),
                     one of OBSERVATIONS, each a state index in 0..n-1 (N_OBSERVATION_STATES):
                     "paper" (16) the paper's state, STATE_THRESHOLDS above;
                     "fine" (64) 8 levels of each of sigma_par, sigma_perp, cut at
                     FINE_CUTS = (-2c, -c, -c/2, 0, c/2, c, 2c).  Reason: these cuts
                     contain the paper's (-c, 0, c), so the fine partition refines the
                     paper's and every 16-state table (the 81 heuristics, a learned
                     paper table) is exactly a 64-state table (``extensions.observations.paper_state``);
                     quantiles of the stationary distribution would not nest.  With
                     c = 2.8 they also spread the mass: at a random direction of the
                     stationary flow (std of sigma_par 3.9, of sigma_perp 6.7), the
                     four bands |sigma_par| < 1.4, < 2.8, < 5.6, beyond hold 29%, 25%,
                     32%, 14% (sigma_perp 17%, 16%, 26%, 41%).  State 8 fine_par + fine_perp.
                     "vorticity" (64) the whole gradient in the pair's frame: in 2D with
                     zero divergence it has three independent components, sigma_par,
                     sigma_perp and the vorticity omega = G_10 - G_01 (rotation-invariant;
                     n.G n_perp = sigma_perp - omega, n_perp.G n_perp = -sigma_par),
                     omega cut at VORTICITY_CUTS = (-2c, 0, 2c) into 4 levels.  Reason:
                     omega / 2 is the solid-body rotation rate, the part of sigma_perp
                     that does not turn with the pair, so omega / 2 is cut at the same
                     +-c as sigma_perp; at the stationary flow (std of omega 11) the
                     levels hold about 31%, 19%, 19%, 31%.  State 4 paper + level(omega).
                     "prev_action" (240) the paper's state and the action taken at the
                     previous decision: state 15 paper + a_prev, with a_prev = passive
                     (0) at the first decision (FIRST_PREV_ACTION).  Reason: before t = 0
                     the pair is released, nobody swimming; a 16th "none" value would
                     add a column used once per episode.
                     "change" (64) the paper's state and the signs of the change of the
                     observed sigma_par and sigma_perp since the previous decision:
                     state 4 paper + 2 [sigma_par(t_j) > sigma_par(t_{j-1})]
                     + [sigma_perp(t_j) > sigma_perp(t_{j-1})], both 0 at the first
                     decision (no change yet: the previous values are the current ones).
                     Every richer state determines its paper state (the paper part,
                     ``extensions.observations.paper_state``): a 16-state table lifted to it acts the same.
                     "ahead" (16) the paper's 4 x 4 levels at the same cuts (-c, 0, c), of the velocity
                     gradient at the END of the coming interval, G(t_{j+1}), projected on the
                     separation direction at the decision, R(t_j): sigma_par = n.G(t_{j+1}) n,
                     sigma_perp = n_perp.G(t_{j+1}) n, n = R(t_j) / |R(t_j)|; at the last decision
                     t_{j+1} is T_max, and the state after it (never acted on) reads G(T_max).
                     Reason: a rung between the present and the forecast reference
                     (``analyses.forecast``, which knows the coming interval's maps fully): partial
                     knowledge of the coming flow, one gradient where the maps hold the whole
                     interval, in the paper's own 16 states so that each table entry gets the same
                     experience at the same budget.  A real swimmer does not see G(t_{j+1}) at t_j;
                     it would need a predictor of it (for the OU flow, the present amplitudes and
                     their correlation time tau_f): "ahead" is the value of a perfect predictor.
                     It is a different partition of the flows, not a refinement: its state does
                     not determine the present paper state, so ``paper_state`` refuses it and
                     ``lift`` lifts to it only tables that do not depend on the state (naive,
                     passive); the 81 heuristics are validated beside it on the same flows under
                     the paper's observation (``study.validation``).
N_PERP_ROTATION      n_perp is n_par rotated by +90 degrees (anticlockwise), so
                     sigma_perp > 0 means the flow turns the pair anticlockwise.
INTEGRATOR           Heun's method (explicit trapezoid), the field taken at the
                     OU amplitudes A_n and A_{n+1} at the ends of the step.
                     Reason: second order for smooth fields, two field
                     evaluations per step, and the natural scheme for a field
                     sampled on the dt grid; chapter 2 compares Euler and RK4.
                     Every model reads it (``ControlParams.integrator``,
                     ``lyapunov``'s ``integrator``); the schemes are written once,
                     as tableaux, in ``lagpair.model.integrators``.
DELTA0               initial separation of the two-particle model, 1e-11 L.
                     Reason: the finite-time Lyapunov exponents over T_max are
                     broad (std ~0.56 around 1.39), so the fastest pairs grow by
                     up to e^18 in one episode; for 99% of pairs to end within 1%
                     of the tangent prediction, delta0 must lie in 1e-13..1e-10
                     (below, round-off in u(X_2) - u(X_1) takes over).  1e-11 is
                     inside that window; with 1e-6 the passive model bias is
                     +3 paired stderr and 10% of pairs end beyond L/(2 pi)
                     (chapters 2 and 3 measure this).
PAIR_DELTA0          separation of the renormalized pair method of chapter 2
                     (``lyapunov``), 1e-6 L: its own constant, not DELTA0.
                     Reason: DELTA0 is set by a pair that is never renormalized
                     over T_max = 5.5 and grows by up to e^18 in an episode; this
                     pair is brought back to PAIR_DELTA0 every renormalization
                     time (1) and grows by a factor of a few in between, so 1e-6
                     stays linear (chapter 2, exercise 1: pair - tangent within
                     the paired stderr).  Chapter 2 finds 1e-11 as good here (the
                     round-off eps |X| / delta0 of u(X_2) - u(X_1), ~1e-5 relative
                     per step, averages out over a trajectory), so accuracy does not
                     force the choice.  A separate constant keeps the estimate of
                     lambda (``python -m lagpair lyapunov``) from moving whenever the
                     control problem's convention moves, and keeps the kernels
                     comparable with their NumPy references to 1e-8 (the
                     references re-subtract (X_1 + R) - X_1 and lose eps / delta0
                     per step).
LAST_INTERVAL        when tau does not divide T_max, the decisions are at
                     t_j = j tau for j < ceil(T_max / tau) and the last interval
                     is shortened to end exactly at T_max ("truncate"); r_E of
                     that interval uses its true duration.  Reason: then
                     -R_lambda is exactly ln(dX(T_max)/dX(0)) / T_max, the
                     controlled Lyapunov exponent of Eq. (totalRlambda), for
                     every tau.  The alternative "drop" ends the episode at the
                     last whole interval floor(T_max / tau) tau.
INITIAL_STATE        each episode starts from stationary OU amplitudes, a pair
                     centre uniform in the periodic cell and an orientation
                     uniform on the circle.
Q0                   the optimistic initial value of every Q(s, a), 1.  Reason:
                     every return is <= 0 on average, so 1 is above every
                     achievable value, and its optimism drains out within the
                     paper's 50,000 episodes (``lagpair.control.learning``'s docstring
                     gives the details; chapter 6 varies it).
CODING               how the learner holds Q(s, a) (``StudyConfig.coding``), one of CODINGS:
                     "table" (the paper's: one value per state and action, Appendix A);
                     "coarse" (a richer observation only): coarse coding with two
                     tilings of different resolution (Sutton & Barto 2018, Sec. 9.5.3-9.5.4),
                     Q(s, a) = W0(p(s), a) + W1(s, a), p(s) the paper state of s
                     (``extensions.observations.paper_state``): the 16-state tiling generalizes across the
                     richer states that share a paper state, the fine one refines it.  The
                     semi-gradient update of each weight takes Appendix A's step of its own
                     visit count, divided by the two tilings (Sutton & Barto's alpha / n),
                     W0 += alpha(n(p, a)) delta / 2 and W1 += alpha(n(s, a)) delta / 2, with
                     delta = target - Q(s, a); W0 starts at Q0, W1 at 0, so Q(s, a) starts
                     at Q0; exploration keeps Eq. (eps) at the richer state's visits.
                     Reason: a table of 64 or 240 states splits the visits that the 16
                     states share (chapter 10: three of them had not settled); the coarse
                     tiling lets the richer learner start from what the 16-state learner
                     learns at its own speed, and learn only the refinement per state.

How the paper's numbers are read
--------------------------------
PAPER_PRECISION      a value the paper quotes to d digits stands for the interval of half a
                     unit of its last digit either side (``quoted_interval``): "lambda ~ 1.4"
                     is [1.35, 1.45], "12%" is [11.5%, 12.5%], a count "all 81" is [80.5, 81.5];
                     a value derived from the model's own constants (the slope -f/lambda_norm
                     = -0.5, f and lambda_norm being set, not measured) is exact; "match or
                     beat" is the half-line [0, inf).  Our value **agrees** when its 95%
                     interval (``analyses.estimates``) overlaps that interval and **differs**
                     otherwise, by the distance from our value to the interval's nearer end in
                     our standard errors.  A claim that an effect is there ("significantly
                     improve", "becomes concave", "require enhanced knowledge") is a claim of
                     a sign, read from the whole interval: agrees when it lies above zero,
                     differs when below, "not resolved" when it holds zero.  A claim about
                     every member of a family (every beta, every heuristic) reads the family's
                     simultaneous intervals and agrees when every member does.  Reason: the
                     paper gives no error bars; the digits it prints are the precision it
                     claims, and a test of agreement needs an interval on both sides.
"""
from __future__ import annotations

import numpy as np

from lagpair._runtime.checks import check_choice, check_multiple, check_positive, fail

DT = 0.01
L_FLOW = 1.0
TAU_F = 1.0
U_RMS = 1.0
TAU = 0.3
T_MAX = 5.5
F_SWIM = 0.7
C_STATE = 2.8
LAMBDA_NORM = 1.4
DELTA0 = 1e-11
PAIR_DELTA0 = 1e-6
INTEGRATOR = "heun"
LAST_INTERVAL = "truncate"
LAST_INTERVAL_CHOICES = ("truncate", "drop")
SCHEDULE_EXPONENT = 0.8
Q0 = 1.0
OBSERVATION = "paper"
#: The observation models, in the order of their kernel codes (``ControlParams.model().observation``).
OBSERVATIONS = ("paper", "fine", "vorticity", "prev_action", "change", "ahead")
#: States of each observation model (OBSERVATION above), by name.
N_OBSERVATION_STATES = {"paper": 16, "fine": 64, "vorticity": 64, "prev_action": 240, "change": 64,
                        "ahead": 16}
#: What each observation model tells the agents beyond the paper's state, in one line (tables of chapter 10).
OBSERVATION_KNOWS = {"paper": "sigma_par, sigma_perp at 4 levels each (the paper's)",
                     "fine": "sigma_par, sigma_perp at 8 levels each",
                     "vorticity": "the paper's state and the vorticity at 4 levels (the whole gradient)",
                     "prev_action": "the paper's state and the previous action (memory)",
                     "change": "the paper's state and the signs of the change of sigma_par, sigma_perp (memory)",
                     "ahead": "sigma_par, sigma_perp at 4 levels each of the gradient at the end of the coming "
                              "interval (the coming flow, partially)"}
#: The observation models that read the coming flow, not the present one: their states do not determine the
#: paper state (OBSERVATION above, "ahead").
COMING_OBSERVATIONS = ("ahead",)
CODING = "table"
#: How the learner holds Q(s, a) (CODING above).
CODINGS = ("table", "coarse")
#: The previous action of "prev_action" at the first decision: passive (nobody swam before t = 0).
FIRST_PREV_ACTION = 0


def state_thresholds(c: float = C_STATE) -> np.ndarray:
    """The cuts (-c, 0, c) of each of sigma_par and sigma_perp (see STATE_THRESHOLDS)."""
    c = check_positive("c", c)
    return np.array([-c, 0.0, c])


def fine_cuts(c: float = C_STATE) -> np.ndarray:
    """The cuts (-2c, -c, -c/2, 0, c/2, c, 2c) of the "fine" observation (see OBSERVATION): the paper's and more."""
    c = check_positive("c", c)
    return np.array([-2.0 * c, -c, -0.5 * c, 0.0, 0.5 * c, c, 2.0 * c])


def vorticity_cuts(c: float = C_STATE) -> np.ndarray:
    """The cuts (-2c, 0, 2c) of the vorticity omega of the "vorticity" observation (omega / 2 cut at +-c)."""
    c = check_positive("c", c)
    return np.array([-2.0 * c, 0.0, 2.0 * c])


def observation_code(observation) -> int:
    """The kernel code of an observation model (its index in OBSERVATIONS); ValueError naming ``observation``."""
    return OBSERVATIONS.index(check_choice("observation", observation, OBSERVATIONS))


def check_coding(coding, observation=OBSERVATION) -> str:
    """``coding`` (one of CODINGS) checked against the observation model: "coarse" needs a richer one than the
    paper's 16 states (CODING); ValueError naming ``coding``."""
    coding = check_choice("coding", coding, CODINGS)
    observation_code(observation)
    if coding == "coarse" and N_OBSERVATION_STATES[observation] == 16:
        rich = ", ".join(o for o in OBSERVATIONS if N_OBSERVATION_STATES[o] > 16)
        fail("coding", f"must be 'table' with observation {observation!r} ('coarse' needs a richer "
                       f"observation: {rich})", coding)
    return coding


def decision_steps(tau: float, T_max: float = T_MAX, dt: float = DT, last: str = LAST_INTERVAL) -> np.ndarray:
    """Number of time steps in each decision interval of an episode.

    ``tau`` and ``T_max`` must be whole multiples of ``dt``.  With
    ``last="truncate"`` the intervals sum to T_max (the last one shortened when
    tau does not divide T_max); with ``last="drop"`` only whole intervals are kept.
    Example: tau = 0.3, T_max = 5.5, dt = 0.01 gives 18 intervals of 30 steps and
    one of 10 ("truncate"), or 18 intervals ("drop").
    """
    dt = check_positive("dt", dt)
    n_tau = check_multiple("tau", tau, dt)
    n_total = check_multiple("T_max", T_max, dt)
    check_choice("last", last, LAST_INTERVAL_CHOICES)
    if n_tau > n_total:  # one decision at t = 0 and none after: not the paper's problem, whatever `last` says
        fail("tau", f"must be <= T_max = {T_max:g} (a decision every tau within the episode)", tau)
    n_full, rest = divmod(n_total, n_tau)
    steps = [n_tau] * n_full
    if rest and last == "truncate":
        steps.append(rest)
    return np.array(steps, dtype=np.int64)


def quoted_interval(text: str) -> tuple:
    """The interval a value quoted by the paper stands for (PAPER_PRECISION): the number written in ``text``
    ("1.4", "12", "-0.5", "81") with half a unit of its last digit either side, (1.35, 1.45), (11.5, 12.5),
    (-0.55, -0.45), (80.5, 81.5); ValueError naming ``text`` if it is not a decimal number."""
    from decimal import Decimal, InvalidOperation

    if not isinstance(text, str):
        fail("text", "must be a decimal number written as a string, e.g. '1.4'", text)
    try:
        value = Decimal(text.strip())
    except InvalidOperation:
        fail("text", "must be a decimal number written as a string, e.g. '1.4'", text)
    if not value.is_finite():
        fail("text", "must be a finite decimal number, e.g. '1.4'", text)
    half = Decimal(5).scaleb(value.as_tuple().exponent - 1)
    return float(value - half), float(value + half)


# ---------------------------------------------------------------------------
# The rough flow (lagpair.extensions.rough): choices of a flow the paper does not define
# ---------------------------------------------------------------------------
#
# The paper's Conclusions ask for the pair "within scales where velocity field is no more differentiable"; it
# gives no flow for it.  lagpair.extensions.rough builds a synthetic Kolmogorov flow, and every choice is here:
#
# ROUGH_SHELLS = 12    shells n = 0..11, wave numbers k_n = k_0 2^n: 3.3 decades of scales.  Reason: the two
#                      ends of the range bend the laws; with 12 shells the fitted S2 exponent over the central
#                      1.5 decades is near 0.72, with 8 shells near 0.83 (for the ideal 2/3).
# ROUGH_K0             k_0 = 2 pi / L, and shell n's four wave vectors are the smooth flow's set K
#                      (flow.WAVE_NUMBERS) times 2^n, rotated by n ROUGH_ROTATION.  Reason: shell 0 is then
#                      exactly the smooth flow (its one-shell limit is the paper's flow, same random numbers), and
#                      the modes at |k| = k_n and sqrt(2) k_n fill each octave at two points.
# ROUGH_ROTATION       pi/4 (sqrt(5) - 1)/2 per shell (the golden fraction of the 45 degrees between K's four
#                      directions).  Reason: K's directions repeat every 45 degrees; unrotated shells would put
#                      every shell's modes on the same four axes (a strongly anisotropic sum); the golden
#                      fraction spreads the shells' directions evenly over the 45 degrees for any number of
#                      shells.  Each mode Re[A e^{ik.x}] with independent Gaussian A_r, A_i is statistically
#                      homogeneous for any k, so the rotated (no longer periodic) flow stays homogeneous.
# ROUGH_RMS_EXPONENT = -1/3, ROUGH_TAU_EXPONENT = -2/3
#                      shell n's velocity-component rms u_n = u_rms (k_n/k_0)^(-1/3) and the correlation time
#                      of its OU amplitudes tau_n = tau_f (k_n/k_0)^(-2/3): Kolmogorov's delta u(l) ~ l^(1/3)
#                      and the eddy time l / delta u(l) ~ l^(2/3).  Reason: the constants are shell 0's, the
#                      smooth flow's u_rms and tau_f, so that tau_n is the smooth flow's ratio of correlation
#                      time to eddy time (tau_f k_0 u_rms = 2 pi) at every shell, and one shell is the paper's flow.
# ROUGH_DT_FRACTION = DT / TAU_F = 0.01
#                      the time step is dt = ROUGH_DT_FRACTION tau_{N-1}, the smooth flow's dt / tau_f at the
#                      smallest shell (the one-shell limit: dt = 0.01).  Reason: the exact OU update needs no
#                      bound, but the pair must follow the smallest shell as the smooth pair follows its flow.
#                      It does not resolve the sweep of the smallest eddies past a tracer that moves at the
#                      flow's full rms speed (the "lab" frame below): pass a smaller dt for that.
# ROUGH_FRAME = "pair" the frame in which the pair is integrated (ROUGH_FRAMES): "pair", the quasi-Lagrangian
#                      frame of the pair's midpoint c, frozen at its start: the tracers sit at c -+ R/2 and
#                      dR/dt = u(c + R/2, t) - u(c - R/2, t); "lab", both tracers advected by the Eulerian
#                      field.  Reason: a kinematic flow has no sweeping of small eddies by large ones; in the
#                      lab frame the large shells carry the pair through frozen small eddies, which decorrelate
#                      at the sweep time r / U instead of their eddy time (Thomson and Devenish, JFM 526, 2005,
#                      predict the loss of Richardson's t^3 law).  In the frame of the pair the shells of scale
#                      ~r decorrelate at their own eddy time, the quasi-Lagrangian idea of Boffetta, Celani,
#                      Crisanti and Vulpiani (PRE 60, 6734, 1999), here in the frame of the pair's midpoint.
#                      Measured with 12 shells (rough.fsle, central 1.35 decades of thresholds): the FSLE slope is
#                      -0.68 +- 0.03 in the frame of the pair (Kolmogorov: -2/3) against -0.40 +- 0.04 in the lab
#                      frame (-0.33 +- 0.06 at dt / 4, so not a time-step effect), and the smooth-scale Lyapunov
#                      exponent 360 +- 20 against 40 +- 2: the sweep decorrelates the small eddies.
# ROUGH_WINDOW = 3     the window of shells that carries the pair (rough.window_pair_kernel, when asked for):
#                      every shell up to 3 below the separation's shell n_r (nearest to log2(1 / (k_0 r))), at
#                      the step ROUGH_DT_FRACTION tau of the finest of them; the finer shells act on the pair as
#                      small fast kicks (their share of the pair diffusivity falls as l^(4/3)) and are left out;
#                      each shell's amplitudes jump by the exact OU update over the time it spent outside.
#                      Reason, measured with 12 shells and 400 pairs in the frame of the pair: the FSLE slope is
#                      -0.673 +- 0.030 with the window of 3 against -0.677 +- 0.025 with every shell, and the
#                      smooth-scale Lyapunov exponent 353 +- 18 against 360 +- 20, at a tenth of the cost; with a
#                      window of 2 the slope over 2.6 decades moves by 0.04 +- 0.02.
# ROUGH_STREAM = 8, ROUGH_FIELD_STREAM = 9
#                      the random streams (sampling.block_generator) of the rough pairs and of the Eulerian field
#                      samples (spectrum, structure function, shell statistics).  Reason: ids outside
#                      sampling.STREAMS, so that no rough-flow number is ever a smooth flow's by accident.
ROUGH_SHELLS = 12
ROUGH_ROTATION = float(np.pi / 4.0 * (np.sqrt(5.0) - 1.0) / 2.0)
ROUGH_RMS_EXPONENT = -1.0 / 3.0
ROUGH_TAU_EXPONENT = -2.0 / 3.0
ROUGH_DT_FRACTION = DT / TAU_F
ROUGH_FRAME = "pair"
ROUGH_WINDOW = 3
#: The frames of the rough pair (ROUGH_FRAME above), in the order of their kernel codes.
ROUGH_FRAMES = ("pair", "lab")
ROUGH_STREAM = 8
ROUGH_FIELD_STREAM = 9


def rough_k0(L: float = L_FLOW) -> float:
    """k_0 = 2 pi / L, the wave number of the rough flow's largest shell (ROUGH_K0 above)."""
    return float(2.0 * np.pi / check_positive("L", L))


# ---------------------------------------------------------------------------
# The controlled rough pair (lagpair.extensions.rough_pair): the paper's problem in the inertial range
# ---------------------------------------------------------------------------
#
# The paper's control problem is posed below the flow's smallest scale, in units of its flow (tau_f, u_rms).
# In the inertial range the only clock and speed at the pair's scale r are its own, so every constant is
# measured in them:
#
# ROUGH_PAIR_DV        delta v(r) = u_rms (k_0 r)^(1/3) for 1/k_{N-1} <= r <= 1/k_0 (Eq. rough-dv), from the
#                      construction (shell n's rms u_rms (k_n / k_0)^(-1/3) at k_n = 1/r), not from a measured
#                      S2: a formula has no error bar and no seed, and S2's fitted prefactor would move with the
#                      sample.  Outside the range it continues linearly, the eddy time t_r = r / delta v(r)
#                      constant: below 1/k_{N-1} the smooth scales, where a velocity difference is r times the
#                      finest shell's strain; above 1/k_0 no eddy is slower than the largest, t_r = 1/(k_0 u_rms).
#                      Reason for the upper end: with delta v = u_rms there, t_r would grow as r and a pair that
#                      left the range would separate by O(1) e-folds per "eddy time" (measured: the proportional
#                      protocol's passive pairs ran away, 200 ms an episode); with one shell delta v(r) = k_0
#                      u_rms r at every r, the paper's scale-free smooth problem.
# ROUGH_PAIR_EDDY_UNIT the paper's constants converted to eddy times with the smooth flow's own eddy time
#                      t_0 = 1 / (k_0 u_rms) = 1 / (2 pi): f = F_SWIM t_0 (ROUGH_PAIR_F = 0.111), c = C_STATE t_0
#                      (ROUGH_PAIR_C = 0.446, the cut c delta v(r) / r of sigma_par and sigma_perp), lambda =
#                      LAMBDA_NORM t_0 (ROUGH_PAIR_LAMBDA = 0.223, per eddy time), tau = TAU / t_0
#                      (ROUGH_PAIR_TAU = 1.885 eddy times).  Reason: with one shell delta v(r) / r = k_0 u_rms = 1 / t_0,
#                      so the cuts, the swimming speed f delta v(r) = F_SWIM r, the cost and the decision time are then
#                      exactly the paper's; the paper's c = 2.8 taken as a number of delta v(r) / r instead would
#                      put the cuts at several standard deviations of the rough pair's sigmas, and leave the
#                      strong levels empty.  Measured with 12 shells (64 episodes): the window's velocity
#                      difference is about 1.5 delta v(r) (the three finer shells add their whole rms), so
#                      |sigma_par| > c_r at 60-75% of the decisions (the smooth flow's 46%).
# ROUGH_PAIR_T_MAX = 16 eddy times, not the paper's T_MAX / t_0 = 34.6.  Reason: the passive pair grows by
#                      0.28 +- 0.01 e-folds per eddy time of its separation (measured, 12 shells, 256 episodes,
#                      proportional protocol), so from the range's centre it leaves the range (3.8 e-folds up)
#                      after about 14 eddy times; with 34.6 most of an episode would be spent above 1/k_0, where
#                      the flow is the smooth-like large-scale one and the problem no longer the inertial range's.
# ROUGH_PAIR_PROTOCOL  "proportional": decision j lasts tau eddy times of the separation r_j at its start, and
#                      the episode T_max / tau decisions (ROUGH_PAIR_PROTOCOLS: also "fixed", a decision every
#                      tau t_r(delta0) of physical time for T_max t_r(delta0)).  Reason: only the proportional
#                      protocol is the same problem at every scale of the range; the fixed one is the paper's
#                      protocol at the scale delta0, and a pair that shrinks under it decides ever more rarely in
#                      its own eddy times.  In both r_E counts each decision's duration in eddy times of r_j, and
#                      the last interval is shortened to end the horizon (LAST_INTERVAL "truncate").
# ROUGH_PAIR_DELTA0    the initial separation, the geometric centre of the inertial range,
#                      (1/k_{N-1} 1/k_0)^(1/2) = 2^(-(N-1)/2) / k_0 (rough_pair_delta0).  Reason: the farthest from
#                      both of the range's ends, where the laws are bent.
# ROUGH_PAIR_WINDOW = ROUGH_WINDOW
#                      the pair is stepped by rough.window_pair_kernel's window of shells in the frame of the pair
#                      (ROUGH_FRAME), and the agents read the velocity difference of the shells the window holds.
#                      Reason: what carries the pair is what it senses; the finer shells, left out of the
#                      dynamics, would only add noise to the states below the resolution of the window.
#                      PairControl(frame="lab") integrates agent 1 advected (and swimming) instead, the smooth
#                      problem's frame: with one shell it is lagpair.model.pair's problem (tested: naive,
#                      passive and a random policy within 3 stderr), which the frame of the pair is not (its
#                      tracers see the Eulerian, not the Lagrangian, time correlation of the shell).
ROUGH_PAIR_EDDY_UNIT = 1.0 / (2.0 * np.pi * U_RMS / L_FLOW)
ROUGH_PAIR_F = F_SWIM * ROUGH_PAIR_EDDY_UNIT
ROUGH_PAIR_C = C_STATE * ROUGH_PAIR_EDDY_UNIT
ROUGH_PAIR_LAMBDA = LAMBDA_NORM * ROUGH_PAIR_EDDY_UNIT
ROUGH_PAIR_TAU = TAU / ROUGH_PAIR_EDDY_UNIT
ROUGH_PAIR_T_MAX = 16.0
#: The decision protocols of the rough pair (ROUGH_PAIR_PROTOCOL above), in the order of their kernel codes.
ROUGH_PAIR_PROTOCOLS = ("fixed", "proportional")
ROUGH_PAIR_PROTOCOL = "proportional"
ROUGH_PAIR_WINDOW = ROUGH_WINDOW


def rough_pair_delta0(n_shells: int = ROUGH_SHELLS, L: float = L_FLOW) -> float:
    """The rough pair's initial separation 2^(-(N-1)/2) / k_0, the inertial range's geometric centre
    (ROUGH_PAIR_DELTA0 above)."""
    return float(2.0 ** (-(n_shells - 1) / 2.0) / rough_k0(L))
