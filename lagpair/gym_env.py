"""The controlled pair as a Gymnasium environment, so that other algorithms can be tried on the same problem.

Needs the optional extra ``gymnasium`` (``pip install lagpair[gym]``).  One
episode is one flow realization in the exact linear model
(:mod:`lagpair.linear`): a random place, orientation and OU history, the
decisions at t_j = j tau up to T_max (``conventions.LAST_INTERVAL``).

* observation: the state 0..15 at the decision time (``Discrete(16)``,
  :mod:`lagpair.states`);
* action: one of the 15 joint actions (``Discrete(15)``, :mod:`lagpair.actions`);
* reward: the scalar r_tot = r_lambda + beta r_E of Eq. (rtot), with
  ``info["vector_reward"] = [r_lambda, r_E]`` (Eqs. rlambda, rE) for
  multi-objective algorithms;
* ``terminated`` is True at T_max (a true end of the task, not a time limit:
  the paper gives no reward after it); ``truncated`` is always False.

Seeding: ``reset(seed=s)`` seeds Gymnasium's ``np_random`` and the flows are
drawn from it (``sampling.draw_realization``), so a seeded reset reproduces
the episode exactly; these flows are *not* the package's validation flows.
"""
from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from .actions import N_ACTIONS
from .linear import allocate_realizations, decision, observe, realize, rescale
from .params import ControlParams
from .rewards import energy_reward, separation_reward, total_reward
from .states import N_STATES
from .validation import check_beta, check_params

__all__ = ["PairEnv"]


class PairEnv(gym.Env):
    """The Lagrangian pair of the paper with scalarization weight ``beta`` (Eq. rtot).

    Parameters: ``beta`` >= 0; ``tau`` the decision time (it replaces
    ``params.tau`` unless None); ``params`` a :class:`~lagpair.params.ControlParams`
    (paper values by default).  Each step is one decision interval.
    """

    metadata = {"render_modes": []}

    def __init__(self, beta: float = 0.0, tau: float | None = 0.3, params: ControlParams | None = None):
        super().__init__()
        self.beta = check_beta("beta", beta)
        params = check_params(params)
        self.params = params if tau is None else params.replace(tau=tau)
        self.observation_space = spaces.Discrete(N_STATES)
        self.action_space = spaces.Discrete(N_ACTIONS)
        self._model = self.params.model()
        self._flow = allocate_realizations(self._model, lanes=1)
        self._j = self.n_decisions  # no episode yet

    @property
    def n_decisions(self) -> int:
        """Decisions per episode (19 at tau = 0.3, T_max = 5.5)."""
        return int(self._model.steps.size)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        # one realization drawn from np_random and reduced to its maps (lagpair.linear.realize)
        realize(self.np_random, self._model, self._flow, 1)
        theta = self._flow.theta[0]
        self._rx, self._ry = float(np.cos(theta)), float(np.sin(theta))
        self._state = int(observe(self._flow.G[0], 0, self._rx, self._ry, self._model.c))
        self._j = 0
        return self._state, {"t": 0.0, "decision": 0}

    def step(self, action):
        if self._j >= self.n_decisions:
            raise RuntimeError("the episode has ended (T_max reached): call reset()")
        if not self.action_space.contains(action):
            raise ValueError(f"action must be an integer in [0, {N_ACTIONS - 1}], got {action!r}")
        a = int(action)
        j = self._j
        m = self._model
        f = self._flow
        s, rx, ry, growth = decision(m, f.G[0], f.Phi[0], f.Psi[0], j, self._rx, self._ry, a)
        self._rx, self._ry, _ = rescale(rx, ry)
        r_lambda = float(separation_reward(growth, m.T_max))
        r_E = float(energy_reward((m.steps[j] * m.swimmers[a]) * m.dt, m.lam_norm, m.T_max))
        self._j += 1
        self._state = int(s)
        terminated = self._j == self.n_decisions
        info = {"vector_reward": np.array([r_lambda, r_E]), "t": float(m.steps[: self._j].sum() * m.dt),
                "decision": self._j}
        return self._state, float(total_reward(r_lambda, r_E, self.beta)), terminated, False, info


#: Gymnasium id: ``gymnasium.make("lagpair/Pair-v0", beta=0.3)`` after ``import lagpair.gym_env``.
ENV_ID = "lagpair/Pair-v0"
if ENV_ID not in gym.registry:
    gym.register(id=ENV_ID, entry_point="lagpair.gym_env:PairEnv")
