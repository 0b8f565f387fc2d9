"""Triangle-patch walls shared by SPH and DEM (3D triangles, 2D line segments).

Modules (import what you need; nothing is compiled or built at import time):

- ``mesh``      ``WallMesh``: arrays, topology (edges), derived geometry (normals,
                pseudonormals, areas, curvature) refreshed by ``move_to``.
- ``shapes``    generators (box, rectangle, cylinder, sphere, circle, plane_patch,
                polyline), ``from_file`` (meshio), ``merge``.
- ``geometry``  numba closest-point primitives (Ericson 2005, 5.1.2 and 5.1.5) and
                the array functions for normals and pseudonormals.
- ``query``     wall cell binning (``query.bins``), ``nearest_wall`` (signed distance
                for SPH, ``query.nearest``) and ``sphere_contacts`` (one contact per
                touched feature, for DEM, ``query.contacts``).
- ``loads``     the fluid particles' reaction on the wall vertices (``state.wall_loads``).
- ``curvature`` Meyer et al. 2003 discrete mean curvature; ``curvature_at``.
- ``schema``    the ``[[walls]]`` case-file section and ``build_walls``.
"""
