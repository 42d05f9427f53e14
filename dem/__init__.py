"""demfem's many-body DEM (Psakhie-Shilko-Smolin movable cellular automata, numba kernels).

The public face: :class:`Simulation` (build from a scene, ``advance``/``run``/``settle``),
:class:`SimulationError` (a blow-up, with the step, the element and the last good state),
:func:`make_packing` (the scene's packing) and :func:`run_scene` (a run with frames, checkpoints
and a summary in a folder). A Lame cylinder, elastic, ramped to its pressure (run from the
repository root)::

    >>> from scene import load_scene
    >>> import dem
    >>> sim = dem.Simulation(load_scene("examples/lame.toml").with_(dem=dict(spacing=0.1)))
    >>> sim.run(settle=False).state.step > 0
    True
    >>> import numpy as np
    >>> i = int(np.argmin(np.hypot(sim.x0[:, 0] - 0.5, sim.x0[:, 1])))  # at the bore, on the x axis
    >>> bool(sim.displacement[i, 0] > 0.0)  # pushed outwards by the pressure
    True

The kernels' interface (bundles built once, the step skeleton of both drivers) is described in
:mod:`dem.kernels`; the numba threading layer is chosen in :mod:`dem.jit`.
"""
from .packing import make_packing
from .run import run_scene
from .simulation import Simulation, SimulationError

__all__ = ["Simulation", "SimulationError", "make_packing", "run_scene"]
