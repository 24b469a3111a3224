"""The private runtime under every layer: numba options, fast math, input checks, files, processes.

Nothing here is physics.  ``jit`` sets the numba options once; ``mathfn`` and
``sumprod`` are kernels with a fixed order of operations (the same bits
however the work is split); ``checks`` is the one layer of input checks (a
``ValueError`` naming the parameter); ``fileio`` reads and writes every file;
``resources``, ``parallel``, ``codeid`` and ``tasks`` run work on processes or
a Dask cluster and keep it resumable.
"""
