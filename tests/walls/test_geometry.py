"""Closest-point primitives (Ericson 2005, 5.1.2 and 5.1.5) against brute-force sampling."""
import numpy as np

from particle_code.walls.geometry import (closest_point_on_segment, closest_point_on_triangle,
                                          closest_point_on_triangle_xyz)


def _sample_triangle(a, b, c, n=200):
    s = np.linspace(0.0, 1.0, n)
    u, v = np.meshgrid(s, s)
    keep = u + v <= 1.0
    u, v = u[keep], v[keep]
    return a + u[:, None] * (b - a) + v[:, None] * (c - a)


def test_closest_point_on_triangle_matches_sampling():
    rng = np.random.default_rng(1)
    for _ in range(40):
        a, b, c = rng.normal(size=(3, 3))
        samples = _sample_triangle(a, b, c)
        step = max(np.linalg.norm(b - a), np.linalg.norm(c - a), np.linalg.norm(c - b)) / 199
        for p in rng.normal(scale=1.5, size=(10, 3)):
            q, code = closest_point_on_triangle(p, a, b, c)
            d = np.linalg.norm(p - q)
            d_sample = np.linalg.norm(samples - p, axis=1).min()
            assert d <= d_sample + 1e-12            # never worse than any point of the triangle
            assert d_sample - d <= step              # and the sampling converges to it
            # feature code agrees with where q lies
            if code == 4:
                assert np.allclose(q, a)
            elif code == 5:
                assert np.allclose(q, b)
            elif code == 6:
                assert np.allclose(q, c)
            elif code in (1, 2, 3):
                u, v = {1: (a, b), 2: (b, c), 3: (c, a)}[code]
                assert np.linalg.norm(np.cross(q - u, v - u)) < 1e-9
            else:
                n = np.cross(b - a, c - a)
                assert abs(np.dot(p - q, b - a)) < 1e-9 and abs(np.dot(p - q, c - a)) < 1e-9
                assert np.linalg.norm(np.cross(p - q, n)) < 1e-9 * np.linalg.norm(n) * 10


def test_barycentric_coordinates_reproduce_the_point():
    rng = np.random.default_rng(2)
    for _ in range(200):
        a, b, c, p = rng.normal(size=(4, 3))
        qx, qy, qz, u, v, w, code = closest_point_on_triangle_xyz(*p, *a, *b, *c)
        assert np.allclose([qx, qy, qz], u * a + v * b + w * c)
        assert abs(u + v + w - 1.0) < 1e-12 and min(u, v, w) >= -1e-12


def test_degenerate_triangle_falls_back_to_edges():
    a, b, c = np.zeros(3), np.array([1.0, 0, 0]), np.array([2.0, 0, 0])
    q, code = closest_point_on_triangle(np.array([0.5, 1.0, 0.0]), a, b, c)
    assert np.allclose(q, [0.5, 0, 0]) and code in (1, 2, 3)


def test_closest_point_on_segment_codes():
    a, b = np.array([0.0, 0.0]), np.array([1.0, 0.0])
    q, code = closest_point_on_segment(np.array([0.3, 2.0]), a, b)
    assert code == 0 and np.allclose(q, [0.3, 0])
    q, code = closest_point_on_segment(np.array([-1.0, 1.0]), a, b)
    assert code == 1 and np.allclose(q, a)
    q, code = closest_point_on_segment(np.array([3.0, -1.0]), a, b)
    assert code == 2 and np.allclose(q, b)
    rng = np.random.default_rng(3)
    for _ in range(50):
        a, b, p = rng.normal(size=(3, 3))
        q, _ = closest_point_on_segment(p, a, b)
        t = np.linspace(0, 1, 2001)[:, None]
        assert np.linalg.norm(p - q) <= np.linalg.norm(a + t * (b - a) - p, axis=1).min() + 1e-12
