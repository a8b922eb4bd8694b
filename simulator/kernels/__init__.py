"""Numba kernels of the simulator: functions of arrays and scalars only.

No classes, no globals other than constants, no I/O or logging. Every kernel is
compiled with ``cache=True, nogil=True`` and is a deterministic function of its
inputs, random numbers included (they come from per-vehicle counter streams in
:mod:`simulator.kernels.rng`, never from a global generator). The Python side
(:mod:`simulator.dynamics`) packs parameters into arrays, owns every buffer and
calls :func:`simulator.kernels.swarm.step_swarm`.

Caching caveat: numba checks a cached kernel against its own source file only, so
after editing a kernel that others call (``rigid_body``, ``sensors``...), also touch
``swarm.py`` or delete the ``*.nbi``/``*.nbc`` files under ``__pycache__``; the
``.py_func`` equality tests catch a stale cache.

Dimension legend, valid inside the kernels only: ``N`` vehicles, ``S`` state values
(13, see :mod:`simulator.kernels.layout`), ``B`` obstacle boxes, ``E`` event slots.
"""
