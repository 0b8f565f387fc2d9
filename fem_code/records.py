"""What the structure side of a coupled run records each coupling step, and its design maxima.

Series (``timeseries.h5`` group ``structure/``):

- ``reaction`` (N): total support force on the structure; ``base_shear`` (N) = -reaction, the
  force the structure puts on its foundation; ``overturning_moment`` (N m): the moment of the
  support forces on the foundation about the base centre (0, 0, z_base);
- ``applied_force`` (N): total interface force received; ``received_moment`` (N m): the moment
  about the origin of the vertex forces received, at the interface vertices (the reference
  configuration: linear theory); ``applied_moment`` (N m): that of the nodal loads the structure
  applies after the transfer (equal to the received one: the transfer is moment-exact);
  ``structure_inertia`` (N): sum M a_abs,
  a_abs = relative acceleration + ground acceleration, so that
  applied_force = base_shear + structure_inertia + (the small mass-proportional damping force);
- ``energy/*`` (J): kinetic and strain energy (relative to the base), external work, the part of it
  done by the interface forces, damping loss, and the balance E - E0 - W + D;
- ``<monitor>_displacement`` (m) at each ``[[structure.monitors]]`` point;
- ``max_von_mises`` (Pa): the largest element-mean von Mises stress, every
  ``structure.stress_interval`` s from the start of the base motion (and its element's centre in
  the summary).
"""
from __future__ import annotations

import numpy as np

from .output import element_von_mises


class StructureRecords:
    def __init__(self, model, case: dict):
        self.model = model
        s = case["structure"]
        g = s["geometry"]
        z_base = -(g["base_thickness"] or 0.0) if g["kind"] == "cylindrical_tank" else 0.0
        self.base_point = np.array([0.0, 0.0, z_base])
        self.stress_interval = s["stress_interval"]
        # design maxima from the start of the base motion: before it the fluid's start-up
        # (the hydrostatic load arriving on an unloaded structure) is not the scene's response
        base = case.get("effects", {}).get("base_excitation")
        self.from_time = base["start"] if base is not None else 0.0
        self.next_stress = 0.0
        self.max_stress = (0.0, 0.0, None)  # (Pa, t, element centre)
        self.last_stress = 0.0

    def declare(self, series) -> None:
        series.declare("reaction", "N", "total support reaction on the structure per axis")
        series.declare("base_shear", "N", "force of the structure on its foundation (-reaction)")
        series.declare("overturning_moment", "N m", "moment of the structure's force on its foundation "
                                                    "about the base centre")
        series.declare("applied_force", "N", "total interface force received (x, y, z)")
        series.declare("received_moment", "N m", "moment about the origin of the interface vertex forces "
                                                 "received (at the undeformed vertices)")
        series.declare("applied_moment", "N m", "moment about the origin of the interface nodal loads applied")
        series.declare("structure_inertia", "N", "sum of M a_abs over the structure")
        for name in ("kinetic", "strain", "external_work", "interface_work", "damping_loss", "balance"):
            series.declare(f"energy/{name}", "J", f"structure: {name.replace('_', ' ')}")
        if self.stress_interval is not None:
            series.declare("max_von_mises", "Pa", "largest element-mean von Mises stress")
        for name in self.model.monitors:
            series.declare(f"{name}_displacement", "m", f"displacement at monitor {name}")

    def sample(self, solver, F: np.ndarray, energy: dict, t: float) -> dict:
        model = self.model
        r = solver.reaction_forces()
        shear = -r.reshape(-1, 3).sum(axis=0)
        moment = -model.moment(r, self.base_point)
        ground = model.loads.ground(t) if model.loads.ground is not None else None
        u = solver.u
        out = {"reaction": -shear, "base_shear": shear, "overturning_moment": moment,
               "applied_force": F.sum(axis=0), "applied_moment": model.moment(solver.interface_load, np.zeros(3)),
               "received_moment": np.cross(model.interface.vertices, F).sum(axis=0),
               "structure_inertia": model.inertia_force(solver.a, ground),
               **{f"energy/{k}": v for k, v in energy.items()},
               **{f"{n}_displacement": u.reshape(-1, 3)[k] for n, k in model.monitors.items()}}
        if self.stress_interval is not None:
            if t >= self.next_stress * (1 - 1e-12) and t >= self.from_time:
                vm = element_von_mises(model, u)
                k = int(np.argmax(vm))
                self.last_stress = float(vm[k])
                if self.last_stress > self.max_stress[0]:
                    centre = model.mesh.p[:, model.mesh.t[:, k]].mean(axis=1)
                    self.max_stress = (self.last_stress, t, centre.tolist())
                self.next_stress = t + self.stress_interval
            out["max_von_mises"] = self.last_stress
        return out

    def design(self, series) -> dict:
        """Maxima from the start of the base motion on, from the recorded series (horizontal
        magnitudes for shear and moment; they survive a restart, which restores the series)."""
        late = np.asarray(series.time) >= self.from_time

        def peak(name, horizontal=False):
            a = np.asarray(series.values[name])[late] if len(series.time) else np.zeros(0)
            if a.size == 0:
                return 0.0
            return float(np.max(np.hypot(a[:, 0], a[:, 1]) if horizontal else np.linalg.norm(a, axis=-1)))

        out = {"max_base_shear_N": peak("base_shear", True),
               "max_overturning_moment_N_m": peak("overturning_moment", True),
               "max_interface_force_N": peak("applied_force"),
               **{f"max_displacement_{n}_m": peak(f"{n}_displacement") for n in self.model.monitors}}
        if self.stress_interval is not None:
            out["max_von_mises_Pa"] = float(np.max(np.asarray(series.values["max_von_mises"])[late], initial=0.0))
            out["max_von_mises_time_s"], out["max_von_mises_at_m"] = self.max_stress[1:]
        return out
