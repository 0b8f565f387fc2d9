"""The structural model built from a checked case, and the solver the coupling calls.

``StructuralModel(case)``: mesh (geometry.py), vector Lagrange basis, K and
consistent M (assembly.py), Rayleigh C, supports (supports.py), prescribed loads
and base excitation (loads.py), the wet-surface patches (interface.py).

``StructuralSolver(model, dt)``: Newmark (newmark.py) over the free DOFs, with the
small API the coupling layer calls every coupling step::

    solver = StructuralSolver(model, dt); solver.init()
    model.interface.vertices, model.interface.triangles     # (V, 3) m, (T, 3) int
    solver.step(interface_vertex_forces, t)                   # (V, 3) N at t_{n+1} = t
    solver.interface_displacements(), solver.interface_velocities()   # (V, 3)
    solver.reactions()   # (3,) N, total support force on the structure per axis
    solver.energy()      # kinetic, strain, external work, damping loss (J)

In base excitation all displacements are relative to the base.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.sparse.linalg import eigsh

from . import assembly, geometry, loads as L
from .factorise import Cholesky
from .interface import Interface
from .material import Material
from .newmark import Newmark, State
from .supports import fixed_dofs, line_dofs


def build_mesh(s: dict):
    """Mesh with named regions from [structure.geometry] and [structure.mesh]."""
    g, m = s["geometry"], s["mesh"]
    kind = g["kind"]
    if kind == "cylindrical_tank":
        return geometry.cylindrical_tank(
            g["radius"], g["height"], g["wall_thickness"], base_thickness=g["base_thickness"] or 0.0,
            roof_thickness=(g["roof_thickness"] or 0.0) if g["roof"] == "fixed" else 0.0,
            sector=g["sector"] or "quarter", element_size=m["element_size"],
            circumferential=m["circumferential"], layers=m["layers"],
            elements_per_bending_length=m["elements_per_bending_length"],
            plate_layers=m["plate_layers"], growth=m["growth"])
    if kind in ("plate", "cantilever"):
        div = [int(v) for v in m["divisions"]]
        gen = geometry.plate if kind == "plate" else geometry.cantilever
        return gen(g["length"], g["width"], g["thickness"], div)
    return geometry.from_file(g["file"], g["regions"])


def default_supports(s: dict) -> tuple[list[dict], str | None]:
    """Supports implied by the geometry: tank base and symmetry planes."""
    g = s["geometry"]
    if g["kind"] != "cylindrical_tank":
        return [], None
    sup = []
    sector = g["sector"] or "quarter"
    if sector == "quarter":
        sup.append({"region": "symmetry_x", "fix": "x"})
    if sector in ("quarter", "half"):
        sup.append({"region": "symmetry_y", "fix": "y"})
    base = g["base"] or "clamped"
    if base == "clamped":
        sup.append({"region": "base", "fix": "xyz"})
        return sup, None
    if (g["base_thickness"] or 0.0) > 0:
        sup.append({"region": "base", "fix": "z"})
    return sup, "pinned"


class StructuralModel:
    """Mesh, basis, matrices, supports, loads and interface of one structure."""

    def __init__(self, case: dict):
        s = case["structure"]
        self.case = case
        self.spec = s
        self.mesh = build_mesh(s)
        self.order = s["mesh"]["element_order"]
        self.basis = assembly.vector_basis(self.mesh, self.order)
        mat = s["material"]
        self.material = Material(mat["E"], mat["nu"], mat["density"])
        self.K = assembly.stiffness(self.basis, self.material).tocsr()
        self.M = assembly.mass(self.basis, self.material).tocsr()
        d = s["damping"]
        if d["ratios"] is not None:
            self.alpha, self.beta = assembly.rayleigh_from_ratios(d["ratios"][0], d["frequencies"][0],
                                                                  d["ratios"][1], d["frequencies"][1])
        else:
            self.alpha, self.beta = d["alpha"], d["beta"]
        self.C = assembly.damping(self.M, self.K, self.alpha, self.beta).tocsr() \
            if (self.alpha or self.beta) else None
        sup, hinge = default_supports(s)
        self.supports = sup + list(s["supports"])
        fixed = [fixed_dofs(self.basis, self.mesh, self.supports)]
        if hinge:
            gt = s["geometry"]
            rm = gt["radius"] + 0.5 * gt["wall_thickness"]
            zb = -(gt["base_thickness"] or 0.0)
            tol = 1e-6 * gt["wall_thickness"]
            fixed.append(line_dofs(self.basis, lambda x: (np.abs(np.hypot(x[0], x[1]) - rm) < tol)
                                   & (np.abs(x[2] - zb) < tol), "xyz"))
        self.fixed = np.unique(np.concatenate(fixed))
        self.free = np.setdiff1d(np.arange(self.basis.N), self.fixed)
        # the rows the support reactions need, and M's rigid-body rows (e_c' M), kept once
        self._fixed_rows = (self.K[self.fixed], self.M[self.fixed],
                            None if self.C is None else self.C[self.fixed])
        self._rigid_mass = np.asarray((self.M @ L.influence_vectors(self.ndof).T).T)  # M symmetric
        self.mass = float(self._rigid_mass[0].sum())  # kg
        self.loads = self._build_loads(s, case.get("effects", {}), case.get("_file"))
        ir = s["interface"]["region"]
        self.interface = Interface(self.mesh, self.order, ir, s["interface"]["transfer"]) if ir else None
        self.monitors = {}
        for mon in s["monitors"]:
            k = int(np.argmin(np.sum((self.mesh.p.T - np.asarray(mon["point"])) ** 2, axis=1)))
            self.monitors[mon["name"]] = k

    @property
    def ndof(self) -> int:
        return self.basis.N

    def _build_loads(self, s, effects, file) -> L.LoadSet:
        ls = L.LoadSet(self.ndof)
        self.applied_point_locations = []
        for load in s["loads"]:
            kind = load["kind"]
            if kind == "pressure":
                f = L.pressure_load(self.basis, self.mesh, load["region"], L.uniform(load["value"]))
            elif kind == "hydrostatic":
                f = L.pressure_load(self.basis, self.mesh, load["region"],
                                    L.hydrostatic(load["specific_weight"], load["surface_level"]))
            elif kind == "traction":
                f = L.traction_load(self.basis, self.mesh, load["region"], load["force"])
            else:
                f, x = L.point_load(self.basis, self.mesh, load["point"], load["force"])
                self.applied_point_locations.append(x)
            ls.add(f, L.time_factor(load["ramp"]))
        if "base_excitation" in effects:
            from scene.excitation import GroundMotion

            gm = GroundMotion(effects["base_excitation"], 3, file)
            ls.set_base_excitation(self.M, gm)
        return ls

    # --- free/full DOF helpers -------------------------------------------------
    def reduce(self, A):
        return A[self.free][:, self.free]

    def expand(self, x_free: np.ndarray) -> np.ndarray:
        x = np.zeros(self.ndof)
        x[self.free] = x_free
        return x

    def static(self, f: np.ndarray | None = None, t: float = 0.0) -> np.ndarray:
        """Solve K u = f on the free DOFs (f default: the prescribed loads at t)."""
        f = self.loads(t) if f is None else f
        return self.expand(Cholesky(self.reduce(self.K), refine=True).solve(f[self.free]))

    def reaction_forces(self, u, v=None, a=None, f=None) -> np.ndarray:
        """Support forces on the structure at the fixed DOFs (N, full DOF vector, zero elsewhere):
        (M a + C v + K u - f) there."""
        K, M, C = self._fixed_rows
        r = K @ u
        if a is not None:
            r += M @ a
        if v is not None and C is not None:
            r += C @ v
        if f is not None:
            r -= f[self.fixed]
        out = np.zeros(self.ndof)
        out[self.fixed] = r
        return out

    def reactions(self, u, v=None, a=None, f=None) -> np.ndarray:
        """Total support force on the structure per axis (N)."""
        return self.reaction_forces(u, v, a, f).reshape(-1, 3).sum(axis=0)

    def moment(self, forces: np.ndarray, about) -> np.ndarray:
        """Moment (N m, 3) about the point ``about`` of a full DOF vector of nodal forces."""
        x = self.basis.doflocs[:, 0::3].T - np.asarray(about, float)
        return np.cross(x, forces.reshape(-1, 3)).sum(axis=0)

    def inertia_force(self, a: np.ndarray, ground_acceleration=None) -> np.ndarray:
        """Total inertia force sum M a_abs (N, 3) of the structure, a_abs = a (relative to the
        base) + a_g (the ground's, m/s^2) in every DOF."""
        out = self._rigid_mass @ a
        if ground_acceleration is not None:
            out += self.mass * np.asarray(ground_acceleration, float)
        return out

    def modes(self, k: int = 6, sigma: float = 0.0):
        """Lowest ``k`` natural frequencies (Hz) and mass-normalised full mode shapes:
        K phi = omega^2 M phi by shift-invert Lanczos (scipy eigsh, sigma in (rad/s)^2)."""
        w2, phi = eigsh(self.reduce(self.K).tocsc(), k=k, M=self.reduce(self.M).tocsc(),
                        sigma=sigma, which="LM")
        order = np.argsort(w2)
        w2, phi = w2[order], phi[:, order]
        full = np.zeros((self.ndof, k))
        full[self.free] = phi
        return np.sqrt(np.maximum(w2, 0.0)) / (2 * math.pi), full

    def vertex_field(self, x: np.ndarray) -> np.ndarray:
        """(nvertices, 3) corner-node values of a full DOF vector."""
        return x.reshape(-1, 3)[: self.mesh.nvertices]


class StructuralSolver:
    """Newmark time stepping of a StructuralModel with interface forces."""

    def __init__(self, model: StructuralModel, dt: float, beta: float | None = None,
                 gamma: float | None = None):
        nm = model.spec["newmark"]
        self.model = model
        self.dt = dt
        Cr = model.reduce(model.C) if model.C is not None else None
        self.integrator = Newmark(model.reduce(model.K), model.reduce(model.M), Cr,
                                  beta if beta is not None else nm["beta"],
                                  gamma if gamma is not None else nm["gamma"])
        self.state: State | None = None
        self.steps = 0
        self._f_full = np.zeros(model.ndof)
        self._f_interface = np.zeros(model.ndof)
        self.work = self.interface_work = 0.0
        self.dissipated = 0.0

    def load(self, t: float, interface_vertex_forces=None) -> np.ndarray:
        f = self.model.loads(t)
        self._f_interface = np.zeros(self.model.ndof)
        if interface_vertex_forces is not None:
            self._f_interface = self.model.interface.load_vector(interface_vertex_forces)
            f = f + self._f_interface
        return f

    def init(self, t0: float = 0.0, u0=None, v0=None, interface_vertex_forces=None) -> State:
        m = self.model
        u0 = np.zeros(m.ndof) if u0 is None else u0
        v0 = np.zeros(m.ndof) if v0 is None else v0
        self._f_full = self.load(t0, interface_vertex_forces)
        self.state = self.integrator.init(u0[m.free], v0[m.free], self._f_full[m.free], t0)
        self._e0 = sum(self.integrator.energy(self.state))
        self.work = self.dissipated = self.interface_work = 0.0
        return self.state

    def step(self, interface_vertex_forces=None, t: float | None = None) -> State:
        """Advance to ``t`` (default t_n + dt) under the interface forces (V, 3) N at that time."""
        s0 = self.state
        dt = self.dt if t is None else t - s0.t
        free = self.model.free
        f_interface0 = self._f_interface[free]
        f = self.load(s0.t + dt, interface_vertex_forces)
        s1 = self.integrator.step(s0, dt, f[free])
        # energy budget (exact for average acceleration): work of the trapezoidal load
        # on the displacement increment, and the damping loss with the mean velocity
        du = s1.u - s0.u
        self.work += 0.5 * (s0.f + s1.f) @ du
        self.interface_work += 0.5 * (f_interface0 + self._f_interface[free]) @ du
        if self.integrator.C is not None:
            vm = 0.5 * (s0.v + s1.v)
            self.dissipated += dt * vm @ (self.integrator.C @ vm)
        self._f_full = f
        self.state = s1
        self.steps += 1
        return s1

    # names of what ``save`` returns (the checkpoint file holds them too)
    SAVED = ("t", "u", "v", "a", "f", "work", "interface_work", "f_interface", "f_full", "dissipated", "e0",
             "steps")

    def save(self) -> dict:
        """The solver's state: Newmark state and energy accounts (plain arrays and numbers)."""
        s = self.state
        return {"t": s.t, "u": s.u.copy(), "v": s.v.copy(), "a": s.a.copy(), "f": s.f.copy(), "work": self.work,
                "interface_work": self.interface_work, "f_interface": self._f_interface.copy(),
                "f_full": self._f_full.copy(), "dissipated": self.dissipated, "e0": self._e0, "steps": self.steps}

    def restore(self, saved: dict) -> None:
        """Back to a ``save``d state: stepping on from it repeats the same computation bit for bit."""
        self.state = State(float(saved["t"]), saved["u"].copy(), saved["v"].copy(), saved["a"].copy(),
                           saved["f"].copy())
        self.work, self.interface_work = float(saved["work"]), float(saved["interface_work"])
        self._f_interface, self._f_full = saved["f_interface"].copy(), saved["f_full"].copy()
        self.dissipated, self._e0, self.steps = float(saved["dissipated"]), float(saved["e0"]), int(saved["steps"])

    # --- outputs ---------------------------------------------------------------
    @property
    def u(self) -> np.ndarray:
        return self.model.expand(self.state.u)

    @property
    def v(self) -> np.ndarray:
        return self.model.expand(self.state.v)

    @property
    def a(self) -> np.ndarray:
        return self.model.expand(self.state.a)

    @property
    def interface_load(self) -> np.ndarray:
        """The full-DOF nodal load vector of the interface forces of the last step (N)."""
        return self._f_interface

    def interface_displacements(self) -> np.ndarray:
        return self.model.interface.gather(self.u)

    def interface_velocities(self) -> np.ndarray:
        return self.model.interface.gather(self.v)

    def reaction_forces(self) -> np.ndarray:
        return self.model.reaction_forces(self.u, self.v, self.a, self._f_full)

    def reactions(self) -> np.ndarray:
        return self.reaction_forces().reshape(-1, 3).sum(axis=0)

    def energy(self) -> dict:
        """Kinetic and strain energy (relative to the base), external work (of which
        ``interface_work`` by the interface forces, the rest by prescribed loads and the base
        excitation's -M 1 a_g) and damping loss since init (J); ``balance`` = E - E0 - W + D
        (zero to round-off for average acceleration)."""
        ek, es = self.integrator.energy(self.state)
        return {"kinetic": ek, "strain": es, "external_work": self.work, "interface_work": self.interface_work,
                "damping_loss": self.dissipated, "balance": ek + es - self._e0 - self.work + self.dissipated}
