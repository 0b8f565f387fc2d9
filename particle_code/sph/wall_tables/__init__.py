"""Wall weight tables: kernel integrals over the space behind a wall, flat and curved.

Harada, Koshizuka & Kawaguchi (2007, "Improvement of the boundary conditions
in smoothed particle hydrodynamics", Computer Graphics & Geometry 9(3):2) and,
for polygon walls, Mitsume, Yoshimura, Murotani & Yamada (2015, Comput. Part.
Mech. 2:73) replace the wall particles by functions of the distance d from a
particle to the wall, integrated once.  Here the integrals are *continuous*
(no wall-particle lattice), so they do not depend on dp; with the support
radius ``Q h`` and q = d/h they are functions of q alone, per kernel and
dimension (``Omega`` is the region behind the wall, y the integration point,
r = |x - y|; N is the Morris viscous sum, (x . grad W) / r^2 = W'/r)::

    Z(d)  = int_Omega W(r) dV                                 dimensionless
    G(d)  = -dZ/dd = int_{wall surface} W(r) dA  (>= 0)       1/m   (grad Z = -G n)
    N(d)  = int_Omega -W'(r) / r dV  (>= 0)                   1/m^2

Z is the wall's share of the kernel's unit integral, so the wall density is
``rho_w Z`` (the continuous form of sum_wall m_j W_ij with wall mass density
rho_w); a particle at the wall (d = 0) has Z = 1/2 and one at the support has
Z = 0.  G is the surface integral of W over the wall (divergence theorem:
grad int_Omega W(x-y) dy = -oint W n_out dA), which gives the pressure-gradient
term; N is the Morris Laplacian's integral over Omega, which gives the no-slip
viscous term.

Modules:

- ``integrals``      the quadrature: surface and volume integrals of the radial
                     kernel behind a flat or curved wall and in a right-angle crease.
- ``build``          the continuous tables (``wall_tables``, ``quadrant_tables``),
                     their grids and ``exact`` (the reference without a table).
- ``lattice``        the same tables as sums over a wall-particle lattice at
                     spacing dp (``lattice_wall_tables``, ``lattice_quadrant_tables``)
                     and ``lattice_sum``.
- ``interpolation``  the lookups inside the wall kernels (``lookup``,
                     ``moment_lookup``, ``quadrant_lookup``, ...).
- ``cache``          the on-disk cache of the tables under ``NUMBA_CACHE_DIR``.

The names below are the package's interface (``_lin``, the 1D table
interpolation, for ``consistent_pressure``); nothing is computed at import time.
"""
from .build import QuadrantTables, WallTables, exact, extrapolation_table, quadrant_tables, wall_tables
from .interpolation import (_lin, flat_weight, lookup, lookup_many, moment_lookup, quadrant_lookup,
                            quadrant_moments)
from .lattice import lattice_quadrant_tables, lattice_sum, lattice_wall_tables

__all__ = ["QuadrantTables", "WallTables", "exact", "extrapolation_table", "quadrant_tables", "wall_tables",
           "flat_weight", "lookup", "lookup_many", "moment_lookup", "quadrant_lookup", "quadrant_moments", "lattice_quadrant_tables",
           "lattice_sum", "lattice_wall_tables"]
