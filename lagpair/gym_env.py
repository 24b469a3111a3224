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

from .actions import N_ACTIONS, RELATIVE, SWIMMERS
from .flow import velocity_gradient
from .linear import interval_maps, linear_decision
from .params import ControlParams
from .sampling import draw_realization
from .states import N_STATES, sigmas_linear, state_index
from .validation import check_nonnegative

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
        self.beta = check_nonnegative("beta", beta)
        params = ControlParams() if params is None else params
        if not isinstance(params, ControlParams):
            raise ValueError(f"params must be a ControlParams, got {type(params).__name__}")
        self.params = params if tau is None else params.replace(tau=tau)
        self.observation_space = spaces.Discrete(N_STATES)
        self.action_space = spaces.Discrete(N_ACTIONS)
        self._steps = self.params.steps
        J = self._steps.size
        fp = self.params.flow
        self._amps = np.empty((self.params.n_steps + 1, fp.sigma.size, 2))
        self._G = np.empty((J, 2, 2))
        self._Phi = np.empty((J, 2, 2))
        self._Psi = np.empty((J, 2, 2))
        self._j = J  # no episode yet
        self._final_G = np.zeros((2, 2))

    @property
    def n_decisions(self) -> int:
        """Decisions per episode (19 at tau = 0.3, T_max = 5.5)."""
        return int(self._steps.size)

    def _state(self, G):
        sp, sq = sigmas_linear(G[0, 0], G[0, 1], G[1, 0], G[1, 1], self._nx, self._ny)
        return int(state_index(sp, sq, self.params.c))

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        fp = self.params.flow
        x0, y0, theta = draw_realization(self.np_random, fp.L, fp.sigma, fp.decay, fp.noise, self._amps)
        x, y = interval_maps(self._amps, fp.k, fp.dt, x0, y0, self._steps, self._G, self._Phi, self._Psi)
        # the gradient at T_max gives the final observation
        _, _, g00, g01, g10, g11 = velocity_gradient(self._amps[-1], fp.k, x, y)
        self._final_G = np.array([[g00, g01], [g10, g11]])
        self._nx, self._ny = float(np.cos(theta)), float(np.sin(theta))
        self._j = 0
        return self._state(self._G[0]), {"t": 0.0, "decision": 0}

    def step(self, action):
        if self._j >= self.n_decisions:
            raise RuntimeError("the episode has ended (T_max reached): call reset()")
        if not self.action_space.contains(action):
            raise ValueError(f"action must be an integer in [0, {N_ACTIONS - 1}], got {action!r}")
        a = int(action)
        j = self._j
        p = self.params
        _, self._nx, self._ny, g = linear_decision(self._G[j], self._Phi[j], self._Psi[j], self._nx, self._ny, a,
                                                   RELATIVE, p.f, p.c)
        r_lambda = -g / p.T_max
        r_E = -p.lam_norm * self._steps[j] * p.flow.dt * SWIMMERS[a] / p.T_max
        self._j += 1
        terminated = self._j == self.n_decisions
        obs = self._state(self._final_G if terminated else self._G[self._j])
        info = {"vector_reward": np.array([r_lambda, r_E]), "t": float(self._steps[: self._j].sum() * p.flow.dt),
                "decision": self._j}
        return obs, float(r_lambda + self.beta * r_E), terminated, False, info


#: Gymnasium id: ``gymnasium.make("lagpair/Pair-v0", beta=0.3)`` after ``import lagpair.gym_env``.
ENV_ID = "lagpair/Pair-v0"
if ENV_ID not in gym.registry:
    gym.register(id=ENV_ID, entry_point="lagpair.gym_env:PairEnv")
