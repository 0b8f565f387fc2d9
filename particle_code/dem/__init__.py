"""DEM: spheres, clumps and polyhedral blocks (one module per effect family).

- ``schema``      the ``[granular]`` section (materials, sphere sources, clumps,
                  blocks), the DEM probe kinds and the cross-field checks.
- ``materials``   per-material properties and the pair tables the contact laws read.
- ``setup``       ``create_grains(case)``: the ``grains`` particle set (+ rigid bodies).
- ``context``     ``DEMContext``, what the effects share on ``grains.dem`` (declared slots).
- ``bodies``      rigid bodies: mass properties, quaternions, the torque-free rotation.
- ``laws``        contact laws (linear spring-dashpot, Hertz-Mindlin) and the shared
                  contact response (tangential history, Coulomb slider).
- ``neighbours``  effect ``grain_neighbours``: Verlet pair list with contact history.
- ``contacts``    effects ``linear_spring_dashpot`` and ``hertz_mindlin`` (sphere-sphere).
- ``rolling``     effect ``rolling_resistance``.
- ``wall_contact`` effect ``sphere_wall_contact`` (sphere-triangle, walls may move).
- ``polyhedra``   effect ``block_contact``: sphere-face contact of polyhedral blocks.
- ``integrator``  effect ``dem_integrator``: symplectic Euler for spheres and bodies.
- ``packing``     gravity-deposition packings, saved to and read from .npz / .h5.
- ``probes``      wall-region force, rigid-body force, energy budget.

DEM runs in 3D only (angular velocity is a vector); ``check_case`` refuses 2D.
"""
