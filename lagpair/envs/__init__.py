"""The controlled pair as Gymnasium environments (``lagpair/MOPair-v0``, ``lagpair/Pair-v0``).

Importing :mod:`lagpair.envs.pair` registers both ids; it needs Gymnasium.
"""

__all__ = ["register_envs"]


def register_envs() -> tuple[str, str]:
    """Register the pair's environments with Gymnasium's registry (needs the extra ``gym``).

    It takes no parameters; registering twice is harmless (the ids are registered when
    :mod:`lagpair.envs.pair` is first imported).

    Returns
    -------
    tuple of str
        The ids, ``("lagpair/Pair-v0", "lagpair/MOPair-v0")``, for ``gymnasium.make`` and
        ``mo_gymnasium.make``.

    Examples
    --------
    >>> import gymnasium
    >>> import lagpair as lp
    >>> scalar_id, vector_id = lp.register_envs()
    >>> env = gymnasium.make(scalar_id, tau=0.3, beta=0.0)
    >>> env.observation_space, env.action_space
    (Discrete(16), Discrete(15))
    """
    from lagpair.envs import pair  # registers on import

    return pair.ENV_ID, pair.MO_ENV_ID

import lazy_loader as _lazy  # noqa: E402

# the modules load on first use (``lagpair.envs.<module>``), so that importing the layer costs nothing
__getattr__, __dir__, _modules = _lazy.attach(__name__, submodules=["pair"])
