"""The reference simulation: a Mohr-Coulomb elasto-plastic finite-element model.

Parameters: :mod:`~mcepm.sim.parameters`; the named presets: :mod:`~mcepm.sim.presets`.
Meshes: :mod:`~mcepm.sim.mesh` (periodic
cell), :mod:`~mcepm.sim.mesh_rectangle` (biaxial sample), :mod:`~mcepm.sim.mesh_checks`. Linear
part: :mod:`~mcepm.sim.assembly`, :mod:`~mcepm.sim.elastic_moduli` (moduli, Voigt and stress
conventions), :mod:`~mcepm.sim.elasticity` (the factorised cell), :mod:`~mcepm.sim.boundary`
(platens and membrane), :mod:`~mcepm.sim.linear_solver`. Response to eigenstrains:
:mod:`~mcepm.sim.response`, :mod:`~mcepm.sim.column_cache`, :mod:`~mcepm.sim.prefetch`,
:mod:`~mcepm.sim.memory`, the named backends :mod:`~mcepm.sim.near_field` and
:mod:`~mcepm.sim.far_grid` (with :mod:`~mcepm.sim.periodic_kernel`). Dynamics:
:mod:`~mcepm.sim.material`, :mod:`~mcepm.sim.model`, :mod:`~mcepm.sim.dynamics` (pure step
functions), :mod:`~mcepm.sim.kernels` (their per-element loops, numba and numpy twins),
:mod:`~mcepm.sim.next_yield`, :mod:`~mcepm.sim.preparation`, :mod:`~mcepm.sim.run_loop`.
Runs and files: :mod:`~mcepm.sim.simulation` (run to a file, checkpoints, resume, cache),
:mod:`~mcepm.sim.run_file` (HDF5 run files), :mod:`~mcepm.sim.records`, :mod:`~mcepm.sim.export`,
:mod:`~mcepm.sim.progress` (the run's progress bar).
"""
