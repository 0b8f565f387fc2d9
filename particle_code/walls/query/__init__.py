"""Queries of particles against the wall mesh: cell binning, candidates, nearest wall, sphere contacts.

- ``bins``      ``build_wall_bins`` / ``refresh_wall_bins``: a uniform grid of bins
                listing every cell within cutoff + skin of each bin, so that a
                point finds its candidate cells in the one bin that holds it.
- ``nearest``   ``nearest_wall`` (SPH): the closest wall point within the cutoff
                and its signed distance by the feature's pseudonormal
                (Baerentzen & Aanaes 2005).
- ``contacts``  ``sphere_contacts`` (DEM): the thesis steps per triangle (plane,
                inside-triangle, edge, vertex), one contact per mesh feature,
                without the shadow contacts of neighbouring small triangles;
                ``candidate_contacts``: the same over each sphere's candidates.
- ``candidates`` ``wall_candidates`` / ``WallCandidateList``: per point the cells
                within its query radius + a skin, listed once and kept while
                point and wall motion stay below the skin (Verlet for walls);
                both queries take them instead of the bins.
- ``cells``     the per-cell numba primitives the three share (closest point,
                feature id, pseudonormal).

The names below are the package's interface; nothing is compiled or built at
import time.  Units: m, m/s.
"""
from .bins import WallBins, build_wall_bins, max_displacement, refresh_wall_bins
from .candidates import WallCandidateList, WallCandidates, wall_candidates
from .contacts import SphereContacts, candidate_contacts, sphere_contacts
from .nearest import WallHits, nearest_wall

__all__ = ["WallBins", "build_wall_bins", "max_displacement", "refresh_wall_bins", "SphereContacts",
           "WallCandidateList", "WallCandidates", "candidate_contacts", "sphere_contacts", "wall_candidates",
           "WallHits", "nearest_wall"]
