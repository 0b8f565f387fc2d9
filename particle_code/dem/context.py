"""``DEMContext``: what the DEM effects share, on ``grains.dem`` (one declared slot each).

``setup.create_grains`` attaches an empty context to the ``grains`` set; the
effects fill the slots they own in their ``setup`` and read the others':

- ``pairs``        owned by ``grain_neighbours`` (``neighbours.pair_list``): the
                   Verlet pair list, read by the sphere-sphere laws, rolling
                   resistance and the wall candidates (its skin and rebuilds);
- ``law``          owned by ``linear_spring_dashpot`` / ``hertz_mindlin``: the
                   contact law that walls, blocks and rolling resistance reuse;
- ``walls``        the ``sphere_wall_contact`` effect (its ``contacts``), read
                   by rolling resistance and the ``wall_force`` probe;
- ``blocks``       the ``block_contact`` effect;
- ``energy_terms`` every effect that stores or dissipates energy (``dissipated``
                   J, ``elastic_energy(state)`` J), summed by ``energy``;
- ``track_energy`` and the ``*_prev`` slots: set by the energy probe's first
                   call, then the integrator keeps the velocities of the step
                   before (leapfrog's kinetic energy, ``energy``).
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np


class ContactLaw(NamedTuple):
    """The sphere-sphere law as the other contacts reuse it (``laws``)."""

    code: int               # ``laws.LINEAR`` or ``laws.HERTZ`` (``laws.contact_law``)
    table: np.ndarray       # (M, M, 5) per-pair parameters (``materials``)
    no_tension: bool        # normal force cut at zero


class DEMContext:
    """The slots the DEM effects share (see the module doc); None until their owner sets them."""

    __slots__ = ("pairs", "law", "walls", "blocks", "wet_blocks", "energy_terms", "track_energy", "velocity_prev",
                 "angular_velocity_prev", "body_velocity_prev", "body_L_prev", "dt")

    def __init__(self):
        self.pairs = None                   # neighbours.PairList
        self.law: ContactLaw | None = None
        self.walls = None                   # wall_contact.SphereWallContact
        self.blocks = None                  # polyhedra.BlockContact
        self.wet_blocks = None              # fluid_solid.wet_blocks.WetBlocks: faces the fluid sees
        self.energy_terms: list = []        # effects with ``dissipated`` (J) and ``elastic_energy(state)`` (J)
        self.track_energy = False           # the integrator keeps the *_prev slots
        self.velocity_prev = None           # (N, 3) m/s, v(t - dt/2) of the last step
        self.angular_velocity_prev = None   # (N, 3) rad/s
        self.body_velocity_prev = None      # (B, 3) m/s, rigid bodies
        self.body_L_prev = None             # (B, 3) kg m^2/s, body-frame angular momentum
        self.dt = 0.0                       # s, the last step
