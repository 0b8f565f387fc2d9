"""Wall candidates (the cells within r + skin, listed at the Verlet rebuilds) give the full search's contacts.

Reference: the full search over the wall bins (``walls.query.sphere_contacts``).  Both go through the
one kernel over the same cells in the same order, so the contacts are expected identical to the bit;
asserted, with room for round-off only: the same (sphere, feature) contacts at every step, forces
within 1e-12 of the largest wall force and positions within 1e-12 of the radius.
"""
import math

import numpy as np
import pytest

import particle_code.dem.wall_contact as wall_contact
from particle_code.walls import shapes
from particle_code.walls.query import build_wall_bins, candidate_contacts, sphere_contacts, wall_candidates
from tests.dem.harness import make_case, material, simulation

R = 0.005
SIDE = 0.1
TOL = 1e-12


def _run(full_search, moving, monkeypatch, steps=2500):
    """28 grains sliding and bouncing in a closed box of triangles (edges 12.5 mm: a grain slides from
    triangle to triangle and goes from wall to wall), around a block with convex edges and corners;
    ``moving``: the walls slide (y) under and into the grains as a wall motion would move them."""
    rng = np.random.default_rng(3)
    # moving walls: grains slower than the walls, so that the walls' motion makes the candidates stale
    speed = 0.1 if moving else 1.5
    c = np.linspace(0.25 * SIDE, 0.75 * SIDE, 3)
    spheres = []
    for layer in range(3):            # a layer sliding on the floor, two falling onto it
        for x in c:
            for y in c:
                r = R * (1 + 0.1 * rng.uniform(-1, 1))
                v = rng.uniform(-speed, speed, 3) * ([1, 1, 0] if layer == 0 else 1)
                spheres.append({"position": [x, y, r if layer == 0 else 0.3 * layer * SIDE], "radius": r,
                                "material": "m", "velocity": v.tolist(),
                                "angular_velocity": rng.uniform(-50, 50, 3).tolist()})
    spheres[0]["velocity"] = [speed / 1.5, speed / 1.5, 0.0]     # at the block's vertical edge x = y = 0.032
    spheres.append({"position": [0.046, 0.046, 0.018], "radius": R, "material": "m",   # onto its corner
                    "velocity": [0.0, 0.0, -speed / 1.5]})
    case = make_case({"materials": [material(restitution=0.9, friction=0.3)], "spheres": spheres},
                     {"grain_neighbours": {}, "linear_spring_dashpot": {}, "sphere_wall_contact": {},
                      "gravity": {}, "dem_integrator": {}}, end=1.0, walls=True)
    # a small block on the floor between the grains gives convex edges and corners to hit
    block = shapes.box([0.032, 0.032, 0.0], [0.043, 0.043, 0.011], 0.0055, inward=False, open_faces=("z0",))
    box = shapes.merge([shapes.box([0.0, 0.0, 0.0], [SIDE, SIDE, SIDE], SIDE / 8), block], ["box", "block"])
    sim = simulation(case, box)
    if full_search:
        monkeypatch.setattr(wall_contact, "candidate_contacts",
                            lambda centers, radii, mesh, bins, candidates: sphere_contacts(centers, radii, mesh, bins))
    x0 = box.vertices.copy()
    # the walls' translation y = A sin(omega t) (``wall_motion``): 0.63 m/s at first, 20 mm out and back
    amp, omega = np.array([0.0, 0.02, 0.0]), 2 * math.pi * 5.0
    rec = {"keys": [], "force": [], "x": [], "unsynced": 0}
    walls = sim.state.grains.dem.walls
    for _ in range(steps):
        sim.advance()
        if moving:
            t = sim.state.t
            box.move_to(x0 + amp * math.sin(omega * t), np.tile(amp * omega * math.cos(omega * t), (len(x0), 1)))
        w = walls.contacts
        rec["keys"].append(w.keys.copy())
        rec["force"].append(w.force.copy())
        rec["x"].append(sim.state.grains["position"].copy())
        rec["unsynced"] += not walls.candidates.synced
    rec["builds"] = walls.candidates.builds
    rec["features"] = np.unique(np.concatenate(rec["keys"]))
    return rec, box


@pytest.mark.parametrize("moving", [False, True], ids=["fixed walls", "moving walls"])
def test_candidate_contacts_equal_full_search_along_a_run(moving, monkeypatch):
    cand, box = _run(False, moving, monkeypatch)
    full, _ = _run(True, moving, monkeypatch)
    fmax = max(float(np.abs(f).max(initial=0.0)) for f in full["force"])
    df = max(float(np.abs(a - b).max(initial=0.0)) for a, b in zip(cand["force"], full["force"]))
    dx = max(float(np.abs(a - b).max()) for a, b in zip(cand["x"], full["x"]))
    same = all(np.array_equal(a, b) for a, b in zip(cand["keys"], full["keys"]))
    n_features = box.n_features
    spheres, features = np.divmod(cand["features"], n_features)
    kinds, _ = box.decode_feature(features)
    print(f"{'moving' if moving else 'fixed'}: {cand['builds']} candidate builds ({cand['unsynced']} steps "
          f"after a wall-motion rebuild), {len(features)} (grain, feature) contacts "
          f"(faces {np.sum(kinds == 0)}, edges {np.sum(kinds == 1)}, vertices {np.sum(kinds == 2)}); "
          f"max |dF| {df:.1e} N of {fmax:.3g} N, max |dx| {dx:.1e} m")
    # the run does what it is for: the candidates change, grains slide across the triangles' edges
    # (a grain touches three or more triangles), touch several walls of the box and the block's
    # convex edges or corners
    faces = features[kinds == 0]
    walls = len(np.unique(box.cell_normal[faces[box.cell_region[faces] == 0]].round(6), axis=0))
    per_grain = np.bincount(spheres[kinds == 0]).max()
    print(f"box walls touched {walls}, at most {per_grain} triangles per grain")
    assert cand["builds"] >= 50
    assert per_grain >= 3 and walls >= (6 if not moving else 2)
    assert np.sum(kinds == 1) + np.sum(kinds == 2) > 0
    assert (cand["unsynced"] > 0) == moving
    assert same
    assert fmax > 0 and df <= TOL * fmax
    assert dx <= TOL * R


def test_candidates_are_complete_while_motion_stays_within_the_skin():
    """Grains displaced by d_s and wall vertices by d_w, d_s + d_w = skin: the contacts are the full search's."""
    rng = np.random.default_rng(11)
    floor = shapes.box([0.0, 0.0, 0.0], [0.1, 0.1, 0.05], 0.007, open_top=True)
    n, skin = 4000, 0.2 * R
    pos = rng.uniform([-0.002, -0.002, -0.002], [0.102, 0.102, 0.03], (n, 3))
    radius = R * (1 + 0.1 * rng.uniform(-1, 1, n))
    bins = build_wall_bins(floor, radius.max() + skin, skin)
    cands = wall_candidates(pos, radius + skin, floor, bins)
    for share in (0.0, 0.5, 1.0):
        d_s, d_w = (1 - share) * skin, share * skin
        step = rng.normal(size=(n, 3))
        moved = pos + 0.999 * d_s * step / np.linalg.norm(step, axis=1)[:, None]
        wiggle = rng.normal(size=floor.vertices.shape)
        floor.move_to(floor.vertices + 0.999 * d_w * wiggle / np.linalg.norm(wiggle, axis=1)[:, None])
        got = candidate_contacts(moved, radius, floor, bins, cands)
        ref = sphere_contacts(moved, radius, floor, bins)
        assert len(ref.sphere) > 500
        for a, b in zip(got, ref):
            assert np.array_equal(a, b)
        floor.move_to(floor.vertices - 0.999 * d_w * wiggle / np.linalg.norm(wiggle, axis=1)[:, None])
