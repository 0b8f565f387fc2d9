"""python -m particle_code CASE [--out DIR] [--set key=value ...] [--progress MODE]"""
import sys

from scene.case import coupled
from scene.cli import program_main


def run(case, out_dir, progress, restart=None):
    if coupled(case):
        from coupling.sides import run_particle_side

        return run_particle_side(case, out_dir, progress, restart)
    from .program import run_case

    return run_case(case, out_dir, progress, restart)


sys.exit(program_main("particle", run))
