"""lagpair: two active particles in a chaotic 2D flow learning to stay together cheaply.

A reproduction of Calascibetta, Biferale, Borra, Celani and Cencini, *Taming
Lagrangian Chaos with Multi-Objective Reinforcement Learning*, Eur. Phys. J. E
(2023).  Modules, by what they hold:

conventions  every choice where the paper is silent, with its reason
validation  the one validation layer (ValueError naming the parameter)
flow        the random Ornstein-Uhlenbeck Fourier-mode flow (Eqs. streamfunction, Amplitudes)
sampling    seeded generators per block of flow realizations (common random numbers)
lyapunov    Lyapunov exponents: tangent dynamics, tracer pairs, finite-time exponents
actions     the 5 single-agent actions and the 15 joint actions (Fig. 1)
states      the 16 states from sigma_par, sigma_perp (Eqs. long_vel, perp_vel)
params      ControlParams: tau, f, c, T_max, ... validated
linear      the exact linearized (tangent) model of the controlled pair
pair        the two-particle model of Eq. (dynamics)
policies    naive, passive, the 81 reduced heuristics; policy tables
evaluation  many policies on the same flows: rewards, standard errors, paired differences
stats       mean and stderr, paired differences, streaming co-moments, line fits, jackknife
pareto      dominance, non-dominated fronts, hypervolume
heuristics  the 81 heuristics at one or several decision times
theory      the tau -> 0 analysis of Sec. 4.2
learning    tabular Q-learning with scalarized rewards (Appendix A)
config      StudyConfig: the one run configuration of a MORL study (and its named scales)
parallel    spreading independent tasks over processes
scoring     validating learned policies with the 81 heuristics on common flows
protocol    the learning protocol of Sec. 3: the Study, run_study
claims      the paper's claims about the learned policies (Sec. 4.1), checked on a Study
plots       the figures of the book
widgets     ipywidgets explorers around the figures
cli         the command line: ``python -m lagpair --help`` (learn, study, bench, ...)
"""

__version__ = "0.1.0"

from ._numba_cache import ensure_cache as _ensure_cache  # noqa: E402 - before any module imports numba

_ensure_cache()
