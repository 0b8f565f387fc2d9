"""SPH: weakly compressible smoothed particle hydrodynamics for the liquid (one module per effect family)."""
