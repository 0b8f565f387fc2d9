"""Fluid-solid interaction: DEM solids in the SPH liquid, by action and reaction.

- ``wet_blocks``: the faces of polyhedral blocks are walls of the fluid (the
  triangle-patch wall machinery: wall weights, mirror pressure, wall viscosity
  and repulsion on a moving surface), and the fluid's reactions on those faces
  are the blocks' load.
"""
