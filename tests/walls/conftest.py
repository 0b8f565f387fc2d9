"""Shared helpers for the wall tests: independent (numpy) references."""
import numpy as np


def closest_on_segments(p, a, b):
    """Closest points of segments ab (M, d) to points p (N, d): (N, M, d)."""
    e = b - a
    ee = np.maximum((e * e).sum(-1), 1e-300)
    t = np.clip(((p[:, None, :] - a[None]) * e[None]).sum(-1) / ee[None], 0.0, 1.0)
    return a[None] + t[..., None] * e[None]


def brute_closest_triangles(p, vertices, cells):
    """Distance (N,) and closest point (N, 3) of p to a triangle set, by plane projection + edges."""
    a, b, c = (vertices[cells[:, k]] for k in range(3))
    n = np.cross(b - a, c - a)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    d = ((p[:, None, :] - a[None]) * n[None]).sum(-1)
    foot = p[:, None, :] - d[..., None] * n[None]
    # inside test by the signs of the three edge cross products against n
    inside = np.ones(d.shape, dtype=bool)
    for u, v in ((a, b), (b, c), (c, a)):
        inside &= (np.cross(v - u, foot - u[None]) * n[None]).sum(-1) >= 0.0
    cand = [np.where(inside[..., None], foot, np.nan)]
    for u, v in ((a, b), (b, c), (c, a)):
        cand.append(closest_on_segments(p, u, v))
    cand = np.stack(cand).transpose(1, 0, 2, 3).reshape(len(p), -1, 3)    # (N, 4M, 3)
    dist = np.linalg.norm(p[:, None, :] - cand, axis=-1)
    dist = np.where(np.isnan(dist), np.inf, dist)
    j = np.argmin(dist, axis=1)
    rows = np.arange(len(p))
    return dist[rows, j], cand[rows, j]


def winding_number(p, vertices, cells):
    """Generalised winding number of closed triangle meshes (van Oosterom & Strackee 1983)."""
    out = np.zeros(len(p))
    for s in range(0, len(p), 256):
        q = p[s:s + 256, None, :]
        a, b, c = (vertices[cells[:, k]][None] - q for k in range(3))
        la, lb, lc = (np.linalg.norm(x, axis=-1) for x in (a, b, c))
        num = (a * np.cross(b, c)).sum(-1)
        den = la * lb * lc + (a * b).sum(-1) * lc + (b * c).sum(-1) * la + (c * a).sum(-1) * lb
        out[s:s + 256] = 2.0 * np.arctan2(num, den).sum(-1) / (4.0 * np.pi)
    return out
