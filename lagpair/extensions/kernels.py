"""The learner and the evaluation of every extension, compiled once each and kept on disk.

The core's loops are generic bodies (:func:`lagpair.control.learning.learn_block_with`,
:func:`lagpair.control.evaluation.block_linear_with`) that take the observation model's kernel and the
coding's functions as arguments, inlined (numba's ``inline="always"``) into the wrapper that names them.
numba keeps a compiled kernel on disk only when it is a module-level function whose callees are known when
it compiles: a kernel that receives a function from Python, or calls a body compiled on its own with a
function argument, is compiled again in every process ("uses dynamic globals").  So each (observation
model, coding) has its own wrapper here, one line that names its functions; importing this module adds them
to the core's tables
(``LEARNING_KERNELS``, ``EVALUATION_KERNELS``, ``CODING_STATES``), which the drivers read once per call,
outside every loop.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from lagpair import conventions as cv
from lagpair._runtime.jit import jit
from lagpair.control import evaluation, learning
from lagpair.control.evaluation import block_linear_with
from lagpair.control.learning import learn_block_with, table_tile, table_update
from lagpair.extensions.coding import coarse_reference, coarse_state, coarse_tile, coarse_update
from lagpair.extensions.observations import (observation_of, observe_ahead, observe_change,
                                             observe_fine, observe_prev_action, observe_vorticity)
from lagpair.model.params import check_params

__all__ = ["learn_reference"]


@jit
def learn_fine(rng, models, unit, count, lrs, codings, re, maps, out_lambda, out_E, first):
    """The table learner of the "fine" observation (``learn_block_with``)."""
    learn_block_with(observe_fine, table_tile, table_update, rng, models, unit, count, lrs, codings, re, maps,
                     out_lambda, out_E, first)


@jit
def learn_vorticity(rng, models, unit, count, lrs, codings, re, maps, out_lambda, out_E, first):
    """The table learner of the "vorticity" observation (``learn_block_with``)."""
    learn_block_with(observe_vorticity, table_tile, table_update, rng, models, unit, count, lrs, codings, re, maps,
                     out_lambda, out_E, first)


@jit
def learn_prev_action(rng, models, unit, count, lrs, codings, re, maps, out_lambda, out_E, first):
    """The table learner of the "prev_action" observation (``learn_block_with``)."""
    learn_block_with(observe_prev_action, table_tile, table_update, rng, models, unit, count, lrs, codings, re,
                     maps, out_lambda, out_E, first)


@jit
def learn_change(rng, models, unit, count, lrs, codings, re, maps, out_lambda, out_E, first):
    """The table learner of the "change" observation (``learn_block_with``)."""
    learn_block_with(observe_change, table_tile, table_update, rng, models, unit, count, lrs, codings, re, maps,
                     out_lambda, out_E, first)


@jit
def learn_ahead(rng, models, unit, count, lrs, codings, re, maps, out_lambda, out_E, first):
    """The table learner of the "ahead" observation (``learn_block_with``)."""
    learn_block_with(observe_ahead, table_tile, table_update, rng, models, unit, count, lrs, codings, re, maps,
                     out_lambda, out_E, first)


@jit
def learn_fine_coarse(rng, models, unit, count, lrs, codings, re, maps, out_lambda, out_E, first):
    """The coarse-coded learner of the "fine" observation (``learn_block_with``)."""
    learn_block_with(observe_fine, coarse_tile, coarse_update, rng, models, unit, count, lrs, codings, re, maps,
                     out_lambda, out_E, first)


@jit
def learn_vorticity_coarse(rng, models, unit, count, lrs, codings, re, maps, out_lambda, out_E, first):
    """The coarse-coded learner of the "vorticity" observation (``learn_block_with``)."""
    learn_block_with(observe_vorticity, coarse_tile, coarse_update, rng, models, unit, count, lrs, codings, re,
                     maps, out_lambda, out_E, first)


@jit
def learn_prev_action_coarse(rng, models, unit, count, lrs, codings, re, maps, out_lambda, out_E, first):
    """The coarse-coded learner of the "prev_action" observation (``learn_block_with``)."""
    learn_block_with(observe_prev_action, coarse_tile, coarse_update, rng, models, unit, count, lrs, codings, re,
                     maps, out_lambda, out_E, first)


@jit
def learn_change_coarse(rng, models, unit, count, lrs, codings, re, maps, out_lambda, out_E, first):
    """The coarse-coded learner of the "change" observation (``learn_block_with``)."""
    learn_block_with(observe_change, coarse_tile, coarse_update, rng, models, unit, count, lrs, codings, re, maps,
                     out_lambda, out_E, first)


@jit
def evaluate_fine(rng, models, unit, count, policies, re, maps, out_lambda, out_E, out_counts, offset):
    """The evaluation of tables of the "fine" observation (``block_linear_with``)."""
    block_linear_with(observe_fine, rng, models, unit, count, policies, re, maps, out_lambda, out_E, out_counts,
                      offset)


@jit
def evaluate_vorticity(rng, models, unit, count, policies, re, maps, out_lambda, out_E, out_counts, offset):
    """The evaluation of tables of the "vorticity" observation (``block_linear_with``)."""
    block_linear_with(observe_vorticity, rng, models, unit, count, policies, re, maps, out_lambda, out_E,
                      out_counts, offset)


@jit
def evaluate_prev_action(rng, models, unit, count, policies, re, maps, out_lambda, out_E, out_counts, offset):
    """The evaluation of tables of the "prev_action" observation (``block_linear_with``)."""
    block_linear_with(observe_prev_action, rng, models, unit, count, policies, re, maps, out_lambda, out_E,
                      out_counts, offset)


@jit
def evaluate_change(rng, models, unit, count, policies, re, maps, out_lambda, out_E, out_counts, offset):
    """The evaluation of tables of the "change" observation (``block_linear_with``)."""
    block_linear_with(observe_change, rng, models, unit, count, policies, re, maps, out_lambda, out_E, out_counts,
                      offset)


@jit
def evaluate_ahead(rng, models, unit, count, policies, re, maps, out_lambda, out_E, out_counts, offset):
    """The evaluation of tables of the "ahead" observation (``block_linear_with``)."""
    block_linear_with(observe_ahead, rng, models, unit, count, policies, re, maps, out_lambda, out_E, out_counts,
                      offset)


learning.LEARNING_KERNELS.update({
    ("fine", "table"): learn_fine, ("vorticity", "table"): learn_vorticity,
    ("prev_action", "table"): learn_prev_action, ("change", "table"): learn_change, ("ahead", "table"): learn_ahead,
    ("fine", "coarse"): learn_fine_coarse, ("vorticity", "coarse"): learn_vorticity_coarse,
    ("prev_action", "coarse"): learn_prev_action_coarse, ("change", "coarse"): learn_change_coarse})
learning.CODING_STATES["coarse"] = coarse_state
evaluation.EVALUATION_KERNELS.update({"fine": evaluate_fine, "vorticity": evaluate_vorticity,
                                      "prev_action": evaluate_prev_action, "change": evaluate_change,
                                      "ahead": evaluate_ahead})


def learn_reference(betas, params=None, episodes: int = 10, seed: int = 0, run: int = 0, q0: float = cv.Q0,
                    schedule_exponent: float = cv.SCHEDULE_EXPONENT, maps: str = "kernel",
                    coding: str = cv.CODING) -> learning.LearningRun:
    """``control.learning.learn_reference`` for every observation model and coding, in plain Python (for tests).

    The states of ``params.observation`` from the plain-NumPy :func:`lagpair.extensions.observations.observation_of`
    (from the previous action and the previous decision's gradient and R for the memory models), not from
    the kernels; ``coding`` = "coarse" the plain-NumPy update of the two tilings
    (:func:`lagpair.extensions.coding.coarse_reference`).  Bit for bit :func:`lagpair.extensions.learn`.
    """
    params = check_params(params)
    observation = params.observation
    coding = cv.check_coding(coding, observation)
    c = params.c

    def state_of(G, j, R, prev_action, prev_R):
        prev_G = None if prev_R is None else G[j - 1]
        # "ahead": the gradient at t_{j+1}, G(T_max) after the last decision (as the kernel, written apart)
        next_G = G[min(j + 1, len(G) - 1)] if observation in cv.COMING_OBSERVATIONS else None
        return int(observation_of(observation, G[j], np.array(R), prev_action, prev_G,
                                  None if prev_R is None else np.array(prev_R), c, next_G))

    run_ = learning.learn_reference(betas, params, episodes, seed, run, q0, schedule_exponent, maps,
                                    state_of=None if observation == "paper" else state_of,
                                    update=coarse_reference(observation) if coding == "coarse" else None)
    return replace(run_, coding=coding)
