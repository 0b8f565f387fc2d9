"""The ``[coupling]`` section: how the particle and structure programs exchange.

A case with a ``[coupling]`` section runs both programs side by side and
exchanges interface forces and displacements every coupling step ``dt``: once
(``sequential_staggered``, weak coupling) or until they agree (``implicit``,
strong coupling with an accelerated fixed-point iteration; coupling/participant.py,
coupling/acceleration.py).  Scheme, step and tolerances live here, in the case file
(as preCICE keeps them in its one configuration file).  ``PART`` is the layer's
entry in ``scene.parts`` (a part with a section and checks, not a program).
"""
from __future__ import annotations

from scene.parts import Part
from scene.schema import CaseError, Choice, Float, Int, Section

SECTIONS = {
    "coupling": Section(optional=True, doc="two-way coupling of particles and structure", fields={
        "scheme": Choice(default="sequential_staggered", choices=("sequential_staggered", "implicit"),
                         doc="sequential_staggered: particles advance with the walls where they are, then the "
                             "structure with their forces, once per step; implicit: the step is repeated until "
                             "the structure's motion and the particles' forces agree"),
        "acceleration": Choice(default=None, choices=("iqn-ils", "aitken", "constant"),
                               doc="implicit scheme: how the next motion iterate is formed (default iqn-ils): "
                                   "IQN-ILS quasi-Newton, Aitken dynamic relaxation, or constant relaxation"),
        "relaxation": Float(default=0.5, positive=True, max=1.0,
                            doc="implicit: the constant relaxation factor; Aitken's and IQN-ILS's first one"),
        "tolerance": Float(default=1e-3, positive=True,
                           doc="implicit: converged when the interface displacement and force change by less "
                               "than this, relative to their norms (2-norm over the vertices)"),
        "max_iterations": Int(default=50, min=1, doc="implicit: passes over one coupling step at most"),
        "not_converged": Choice(default="stop", choices=("stop", "warn"),
                                doc="implicit: a step unconverged after max_iterations ends the run (stop) or "
                                    "is taken as it is with a warning (warn)"),
        "reuse": Int(default=8, min=0, doc="iqn-ils: past coupling steps whose secant columns are kept"),
        "filter": Float(default=1e-2, positive=True, max=1.0,
                        doc="iqn-ils: QR2 filter, a column whose part independent of the newer ones is below "
                            "this fraction of its norm is dropped"),
        "dt": Float(positive=True, unit="s",
                    doc="coupling step = structural time step; the particle side takes sub-steps within it"),
        "checkpoint_interval": Int(default=None, min=1, doc="write a checkpoint every this many coupling steps"),
        "receive_timeout": Float(default=30.0, positive=True, unit="s",
                                 doc="a partner silent this long is taken as dead and the job ends"),
        "startup_timeout": Float(default=600.0, positive=True, unit="s",
                                 doc="the same for the first coupling step, which includes the partner's "
                                     "set-up (numba compilation on a cold cache, wall-weight tables)"),
        "stability": Section(doc="stop an unstable staggered run (coupling/stability.py)", fields={
            "guard": Choice(default="auto", choices=("auto", "energy", "off"),
                            doc="energy: end the run with an error when the structure's energy grows past "
                                "what the fluid's mean load can supply; auto: energy when fluid or grains "
                                "load the interface, off for a prescribed load"),
            "window": Int(default=20, min=2, doc="coupling steps over which the energy growth is measured"),
            "growth": Float(default=1.5, min=1.0, doc="energy factor over the window that counts as growing"),
            "trend": Int(default=5, min=1, doc="windows over which a steady rise (window after window) by the "
                                               "growth factor in all counts as growing too (slow divergence)"),
            "ceiling": Float(default=5.0, positive=True,
                             doc="energy / (mean interface force . displacement) beyond which growth is "
                                 "unstable (a stable run under a dead load stays below 1)"),
        }),
    }),
}


def check_case(case: dict, file: str | None) -> None:
    from particle_code.schema import loads_interface

    if case.get("coupling") is None:
        if loads_interface(case) and case.get("structure") is not None:
            raise CaseError(file, "coupling", "missing; a case with particles and a [structure] couples them: "
                            "add [coupling] with dt")
        return

    if not loads_interface(case) or case.get("structure") is None:
        raise CaseError(file, "coupling", "needs a [structure] and particles ([fluid], [granular]) "
                        "or [effects.prescribed_load] to load it")
    c = case["coupling"]
    if c["scheme"] != "implicit" and c["acceleration"] is not None:
        raise CaseError(file, "coupling.acceleration", f'{c["acceleration"]!r} accelerates the iterations of '
                        'the implicit scheme; set coupling.scheme = "implicit" or remove it')
    if case["coupling"]["dt"] > case["time"]["end"]:
        raise CaseError(file, "coupling.dt", f"{case['coupling']['dt']:g} s is longer than time.end")


PART = Part(name="coupling", order=2, sections=SECTIONS, check_case=check_case)
