"""lagpair: two active particles in a chaotic 2D flow learning to stay together cheaply.

A reproduction of Calascibetta, Biferale, Borra, Celani and Cencini, *Taming
Lagrangian Chaos with Multi-Objective Reinforcement Learning*, Eur. Phys. J. E
(2023).  Modules, by what they hold:

conventions  every choice where the paper is silent, with its reason
validation  the one validation layer (ValueError naming the parameter)
_jit        the numba options, set once (``jit``, ``jit_inline``)
mathfn      sine, cosine and logarithm as short polynomials (vectorizable, the same bits in SIMD)
flow        the random Ornstein-Uhlenbeck Fourier-mode flow (Eqs. streamfunction, Amplitudes)
integrators the time steppers (Euler, Heun, RK4 tableaux) of the tangent map and of two tracers
sampling    seeded generators per block of flow realizations (common random numbers), the block loop
pcg64       NumPy's PCG64 and its ziggurat normals with the generator's step inlined in the kernels (the same bits)
lyapunov    Lyapunov exponents: tangent dynamics, tracer pairs, finite-time exponents
actions     the 5 single-agent actions and the 15 joint actions (Fig. 1)
states      the 16 states from sigma_par, sigma_perp (Eqs. long_vel, perp_vel)
rewards     r_lambda, r_E, r_tot (Eqs. rlambda, rE, rtot), each written once
params      ControlParams: tau, f, c, T_max, ... validated; Model, the bundle every kernel takes
linear      the exact linearized (tangent) model of the controlled pair: flow maps at a unit step, the maps of
            every tau composed from them, one decision step
pair        the two-particle model of Eq. (dynamics)
policies    naive, passive, the 81 reduced heuristics; policy tables
evaluation  many policies on the same flows: rewards, standard errors, paired differences
diagnostics per-decision traces of episodes and the visitation of the 16 states
sensitivity how much the results hinge on the open choices (c, last interval, delta0, the model)
stats       mean and stderr, paired differences, streaming co-moments, line fits, jackknife
sumprod     the cross co-moments' sums of products, by a tiled kernel in np.einsum's order of additions
pareto      dominance, non-dominated fronts, hypervolume
heuristics  the 81 heuristics at one or several decision times
theory      the tau -> 0 analysis of Sec. 4.2
learning    tabular Q-learning with scalarized rewards (Appendix A), every tau of a run on one flow pass
config      StudyConfig: the one run configuration of a MORL study (and its named scales)
resources   the CPUs and the memory this process may use (affinity, cgroup limits)
parallel    spreading independent tasks over processes
codeid      the identity of the package's code (a digest of its source), which caches and workers must share
tasks       a study as tasks: the resumable on-disk store, local processes or a Dask cluster
schedule    a task graph simulated on W workers (list scheduling), and Dask's per-task overhead measured
scoring     validating learned policies with the 81 heuristics on common flows (validation tasks)
study       a MORL study's result held as moments (Study, Validated) and its file format
protocol    the learning protocol of Sec. 3 as tasks: selection and test flows, run_study / run_studies
verdicts    every verdict in one form: effect, stderr, threshold, the smallest detectable effect, the answer
headlines   the three named gains, the protocol's spread over replications, the open-choice shifts, the rule
            for "learning pays", the selection bias and its null
mechanism   counter-rotation over the 16 states and the alignment with the compressing direction it buys
claims      the paper's claims about the learned policies (Sec. 4.1), checked on a Study
reproduce   every study the chapters load, in one call (``python -m lagpair reproduce``)
decision_time  where in tau learning pays: improvement map, hypervolumes, concavity of the fronts
forecast    the one-interval clairvoyant reference: the best action knowing the coming interval's maps
search      local search over policy tables on common random numbers: how far from optimal (chapter 8)
fileio      the one reader and writer of every file: .npz checked from its headers, bounded JSON, atomic writes
plots       the figures of the book
widgets     ipywidgets explorers around the figures, and their kernel-free versions for the HTML
gym_env     the pair as a multi-objective Gymnasium environment (vector reward), and its scalarization
bench       the speed benchmark (``python -m lagpair bench --json``)
cli         the command line: ``python -m lagpair --help`` (learn, study, bench, ...)
"""

__version__ = "0.1.0"

from ._numba_cache import ensure_cache as _ensure_cache  # noqa: E402 - before any module imports numba

_ensure_cache()
