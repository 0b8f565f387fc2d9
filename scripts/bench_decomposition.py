"""Ghost exchange of the slab decomposition: packed buffers against pickled dicts of arrays.

    .venv/bin/mpiexec -n 2 .venv/bin/python scripts/bench_decomposition.py [--particles 1e5 3e5]

On two ranks, a fluid set with the fields of a WCSPH dam break (2D: 22 float64 columns and
the decomposition's ids) sends a ghost layer of ``--share`` of its rows to the other rank,
``--repeats`` times, once through ``decomposition.exchange_rows`` (one Alltoall of counts,
one Alltoallv of a packed float64 buffer) and once as the former pickled ``comm.alltoall`` of
dicts; prints ms per exchange and the ratio (rank 0).

    .venv/bin/mpiexec -n 2 .venv/bin/python scripts/bench_decomposition.py --setup [--spacings 0.01 0.007]

Set-up memory instead: ``cases/dam_break_3d.toml``'s column at ``--spacings`` (m), each rank's peak of
traced allocations (numpy's included) while it builds its part of the initial fluid, the former way
(every rank builds the whole fluid and takes its slab) and the present one (the slabs planned from the
lattice streamed a layer at a time, then only the own slab built); MB per rank and the ratio.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from particle_code.decomposition import RowPacker, exchange_rows  # noqa: E402
from particle_code.fields import ParticleSet  # noqa: E402

FIELDS = {"position": 2, "velocity": 2, "acceleration": 2, "density": 1, "density_rate": 1, "pressure": 1,
          "mass": 1, "partition_position": 2, "kernel_sum": 1, "free_surface": 1, "wall_distance": 4,
          "wall_normal": 4}


def setup_memory(comm, spacings) -> None:
    import tracemalloc

    from mpi4py import MPI

    from particle_code.decomposition import SlabDecomposition
    from particle_code.sph.constants import fluid_constants
    from particle_code.sph.setup import create_fluid, lattice_chunks
    from scene.case import load_case

    rows = []
    for dp in spacings:
        case = load_case(Path(__file__).resolve().parents[1] / "cases" / "dam_break_3d.toml", [f"fluid.spacing={dp}"])
        fl = fluid_constants(case)
        peaks = {}
        for way in ("whole fluid, then the slab", "own slab only"):
            split = SlabDecomposition(comm, case, fl)
            tracemalloc.start()
            split.plan(lambda: (pts for _, pts in lattice_chunks(case, fl)))
            if way == "own slab only":
                part = create_fluid(case, fl, keep=split.owns)
            else:
                whole = create_fluid(case, fl)
                mine = split.owns(whole["position"])
                part = {n: a[mine] for n, a in whole.arrays.items()}
                del whole
            peaks[way] = tracemalloc.get_traced_memory()[1] / 1e6
            tracemalloc.stop()
            owned = len(part["position"])
            del part
        total = comm.allreduce(owned)
        worst = {w: comm.allreduce(v, op=MPI.MAX) for w, v in peaks.items()}
        rows.append((dp, total, owned, worst))
    if comm.rank == 0:
        print("| spacing (m) | fluid particles | owned by a rank | whole fluid, then the slab (MB) | "
              "own slab only (MB) | ratio |")
        print("|---|---|---|---|---|---|")
        for dp, total, owned, w in rows:
            a, b = w["whole fluid, then the slab"], w["own slab only"]
            print(f"| {dp:g} | {total} | {owned} | {a:.1f} | {b:.1f} | {a / b:.2f} |")


def main() -> None:
    from mpi4py import MPI

    ap = argparse.ArgumentParser()
    ap.add_argument("--particles", type=float, nargs="+", default=[1e4, 1e5, 3e5])
    ap.add_argument("--share", type=float, default=0.1, help="ghost rows sent, a share of the set")
    ap.add_argument("--repeats", type=int, default=20)
    ap.add_argument("--setup", action="store_true", help="measure the set-up's memory instead (module doc)")
    ap.add_argument("--spacings", type=float, nargs="+", default=[0.01, 0.007])
    args = ap.parse_args()
    comm = MPI.COMM_WORLD
    if args.setup:
        setup_memory(comm, args.spacings)
        return
    rows = []
    for n in map(int, args.particles):
        f = ParticleSet("fluid", n, 2)
        for name, k in FIELDS.items():
            a = f.add(name, k)
            a[...] = np.random.default_rng(comm.rank).random(a.shape)
        f.add("particle_id", 1, dtype=np.int64)[:] = np.arange(n)
        send = np.arange(int(args.share * n))
        outgoing = [None if s == comm.rank else {m: f[m][send] for m in f.arrays} for s in range(comm.size)]
        packer = RowPacker(f, list(f.arrays))
        timings = {}
        for name, exchange in (("packed", lambda: exchange_rows(comm, packer, outgoing)),
                               ("pickled", lambda: comm.alltoall(outgoing))):
            exchange()
            comm.Barrier()
            start = time.perf_counter()
            for _ in range(args.repeats):
                got = exchange()
            timings[name] = 1e3 * (time.perf_counter() - start) / args.repeats
        other = [d for d in got if d is not None][0]
        assert all(np.array_equal(other[m], exchange_rows(comm, packer, outgoing)[1 - comm.rank][m]) for m in f.arrays)
        rows.append((n, len(send), timings["packed"], timings["pickled"]))
    if comm.rank == 0:
        print("| particles per rank | ghost rows sent | packed (ms) | pickled (ms) | pickled / packed |")
        print("|---|---|---|---|---|")
        for n, g, packed, pickled in rows:
            print(f"| {n} | {g} | {packed:.2f} | {pickled:.2f} | {pickled / packed:.2f} |")


if __name__ == "__main__":
    main()
