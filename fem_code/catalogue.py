"""Structure-side effects for the registry (scene.effects).

The structural program's physics is fixed (linear elastodynamics, Newmark), so
it registers no effect of its own.  The one effect a case switches on that
changes the structure's step is ``base_excitation`` (registered once, with
``program = "both"``, in ``particle_code.body_forces``): the structure reads the
same ``[effects.base_excitation]`` parameters and builds the effective load
-M 1 a_g(t) into its load vector (``fem_code.loads.LoadSet.set_base_excitation``).
"""
