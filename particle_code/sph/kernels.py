"""SPH smoothing kernels W(r, h) and dW/dr(r, h), 2D and 3D, as numba functions.

Two kernels, chosen by name in the case (``[fluid] kernel = "morris_quintic"`` or
``"wendland_c2"``):

- ``morris_quintic``: the quintic spline of Morris, Fox & Zhu (1997, J. Comput.
  Phys. 136:214, eq. 8 there), support 3h, q = r/h::

      W = s[(3-q)^5 - 6(2-q)^5 + 15(1-q)^5]   0 <= q < 1
      W = s[(3-q)^5 - 6(2-q)^5]               1 <= q < 2
      W = s(3-q)^5                            2 <= q < 3
      s = 7/(478 pi h^2) (2D),  1/(120 pi h^3) (3D)

- ``wendland_c2``: Wendland's C2 function (Wendland 1995, Adv. Comput. Math.
  4:389; SPH form of Dehnen & Aly 2012, MNRAS 425:1068, table 1), support 2h::

      W = s (1 - q/2)^4 (2q + 1)              0 <= q < 2
      s = 7/(4 pi h^2) (2D),  21/(16 pi h^3) (3D)
      dW/dr = -5 s q (1 - q/2)^3 / h

Units: r and h in m; W in 1/m^dim; dW/dr in 1/m^(dim+1).

How a compiled pair loop receives the kernel: ``KERNELS[name]`` is a ``Kernel``
record holding the support ratio (support / h), an integer ``code`` and the
numba functions ``w[dim]``, ``dwdr[dim]`` and ``fac[dim]`` (= (1/r) dW/dr, the
factor the gradient x_ab (1/r) dW/dr needs, finite at r -> 0) for Python-level
use and table building.  The pair loops of the SPH effects take the integer
``code`` and the dimensional scales of ``Kernel.scales(dim, h)`` and call
``shape_w(code, q)`` / ``shape_fac(code, q)``: a numba function passed as an
argument makes the loop's cache key unreproducible, so every new process
recompiled each loop (12-15 s at the first step); an integer argument caches.
The branch on ``code`` is the same for every pair, so it predicts perfectly
(its cost is measured in ``tests/sph/test_kernels.py``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from numba import njit

_S2_MQ = 7.0 / (478.0 * math.pi)
_S3_MQ = 1.0 / (120.0 * math.pi)
_S2_WC2 = 7.0 / (4.0 * math.pi)
_S3_WC2 = 21.0 / (16.0 * math.pi)


# ---------------------------------------------------------------- Morris quintic
@njit(cache=True, inline="always", fastmath=True)
def _mq_shape(q):
    """(3-q)^5 - 6(2-q)^5 + 15(1-q)^5, truncated at the support (dimensionless)."""
    if q >= 3.0:
        return 0.0
    a = 3.0 - q
    a2 = a * a
    f = a2 * a2 * a
    if q < 2.0:
        b = 2.0 - q
        b2 = b * b
        f -= 6.0 * b2 * b2 * b
        if q < 1.0:
            c = 1.0 - q
            c2 = c * c
            f += 15.0 * c2 * c2 * c
    return f


@njit(cache=True, inline="always", fastmath=True)
def _mq_dshape(q):
    """d/dq of ``_mq_shape``: -5(3-q)^4 + 30(2-q)^4 - 75(1-q)^4 (truncated)."""
    if q >= 3.0:
        return 0.0
    a = 3.0 - q
    a2 = a * a
    f = -5.0 * a2 * a2
    if q < 2.0:
        b = 2.0 - q
        b2 = b * b
        f += 30.0 * b2 * b2
        if q < 1.0:
            c = 1.0 - q
            c2 = c * c
            f -= 75.0 * c2 * c2
    return f


@njit(cache=True, inline="always", fastmath=True)
def mq_w2(r, h):
    """Morris quintic W in 2D (1/m^2)."""
    return _S2_MQ / (h * h) * _mq_shape(r / h)


@njit(cache=True, inline="always", fastmath=True)
def mq_w3(r, h):
    """Morris quintic W in 3D (1/m^3)."""
    return _S3_MQ / (h * h * h) * _mq_shape(r / h)


@njit(cache=True, inline="always", fastmath=True)
def mq_dwdr2(r, h):
    """Morris quintic dW/dr in 2D (1/m^3)."""
    return _S2_MQ / (h * h * h) * _mq_dshape(r / h)


@njit(cache=True, inline="always", fastmath=True)
def mq_dwdr3(r, h):
    """Morris quintic dW/dr in 3D (1/m^4)."""
    return _S3_MQ / (h * h * h * h) * _mq_dshape(r / h)


@njit(cache=True, inline="always", fastmath=True)
def _mq_dshape_over_q(q):
    # dshape/q is finite at q -> 0 (dshape ~ -q(...)), but the three polynomials
    # cancel there; below q = 1e-6 the limit value is used instead.
    if q < 1e-6:
        return -120.0  # d2shape/dq2 at q = 0: 20*27 - 120*8 + 300
    return _mq_dshape(q) / q


@njit(cache=True, inline="always", fastmath=True)
def mq_fac2(r, h):
    """Morris quintic (1/r) dW/dr in 2D (1/m^4)."""
    return _S2_MQ / (h * h * h * h) * _mq_dshape_over_q(r / h)


@njit(cache=True, inline="always", fastmath=True)
def mq_fac3(r, h):
    """Morris quintic (1/r) dW/dr in 3D (1/m^5)."""
    return _S3_MQ / (h * h * h * h * h) * _mq_dshape_over_q(r / h)


# ---------------------------------------------------------------- Wendland C2
@njit(cache=True, inline="always", fastmath=True)
def _wc2_shape(q):
    if q >= 2.0:
        return 0.0
    a = 1.0 - 0.5 * q
    a2 = a * a
    return a2 * a2 * (2.0 * q + 1.0)


@njit(cache=True, inline="always", fastmath=True)
def _wc2_dshape_over_q(q):
    """(1/q) d/dq of (1-q/2)^4 (2q+1) = -5 (1-q/2)^3."""
    if q >= 2.0:
        return 0.0
    a = 1.0 - 0.5 * q
    return -5.0 * a * a * a


@njit(cache=True, inline="always", fastmath=True)
def wc2_w2(r, h):
    """Wendland C2 W in 2D (1/m^2)."""
    return _S2_WC2 / (h * h) * _wc2_shape(r / h)


@njit(cache=True, inline="always", fastmath=True)
def wc2_w3(r, h):
    """Wendland C2 W in 3D (1/m^3)."""
    return _S3_WC2 / (h * h * h) * _wc2_shape(r / h)


@njit(cache=True, inline="always", fastmath=True)
def wc2_dwdr2(r, h):
    """Wendland C2 dW/dr in 2D (1/m^3)."""
    q = r / h
    return _S2_WC2 / (h * h * h) * q * _wc2_dshape_over_q(q)


@njit(cache=True, inline="always", fastmath=True)
def wc2_dwdr3(r, h):
    """Wendland C2 dW/dr in 3D (1/m^4)."""
    q = r / h
    return _S3_WC2 / (h * h * h * h) * q * _wc2_dshape_over_q(q)


@njit(cache=True, inline="always", fastmath=True)
def wc2_fac2(r, h):
    """Wendland C2 (1/r) dW/dr in 2D (1/m^4)."""
    return _S2_WC2 / (h * h * h * h) * _wc2_dshape_over_q(r / h)


@njit(cache=True, inline="always", fastmath=True)
def wc2_fac3(r, h):
    """Wendland C2 (1/r) dW/dr in 3D (1/m^5)."""
    return _S3_WC2 / (h * h * h * h * h) * _wc2_dshape_over_q(r / h)


# ---------------------------------------------------------------- by code
WENDLAND_C2 = 0
MORRIS_QUINTIC = 1


@njit(cache=True, inline="always", fastmath=True)
def shape_w(code, q):
    """Dimensionless kernel shape at q = r/h: W = w_scale * shape_w (``Kernel.scales``); 0 beyond the support."""
    if code == WENDLAND_C2:
        return _wc2_shape(q)
    return _mq_shape(q)


@njit(cache=True, inline="always", fastmath=True)
def shape_fac(code, q):
    """Dimensionless (1/q) d shape/dq: (1/r) dW/dr = fac_scale * shape_fac (``Kernel.scales``); 0 beyond the support."""
    if code == WENDLAND_C2:
        return _wc2_dshape_over_q(q)
    return _mq_dshape_over_q(q)  # 0 beyond q = 3: _mq_dshape is cut there


_SIGMA = {(WENDLAND_C2, 2): _S2_WC2, (WENDLAND_C2, 3): _S3_WC2,
          (MORRIS_QUINTIC, 2): _S2_MQ, (MORRIS_QUINTIC, 3): _S3_MQ}


@dataclass(frozen=True)
class Kernel:
    """A smoothing kernel: support = ``support_ratio`` * h; functions by dimension.

    ``w[dim](r, h)`` is W, ``dwdr[dim](r, h)`` is dW/dr, ``fac[dim](r, h)`` is
    (1/r) dW/dr (so that grad_a W_ab = x_ab * fac), numba functions callable
    from Python and from loops that name them as globals.  Cached pair loops use
    ``code`` with ``shape_w`` / ``shape_fac`` and ``scales(dim, h)`` instead.
    """

    name: str
    support_ratio: float
    w: dict
    dwdr: dict
    fac: dict
    code: int = WENDLAND_C2

    def support(self, h: float) -> float:
        """Support radius (m) for smoothing length ``h`` (m)."""
        return self.support_ratio * h

    def scales(self, dim: int, h: float) -> tuple[float, float]:
        """(w_scale, fac_scale): W = w_scale shape_w(code, r/h) (1/m^dim) and
        (1/r) dW/dr = fac_scale shape_fac(code, r/h) (1/m^(dim+2)); sigma/h^dim, sigma/h^(dim+2)."""
        s = _SIGMA[(self.code, dim)]
        return s / h ** dim, s / h ** (dim + 2)


KERNELS = {
    "morris_quintic": Kernel("morris_quintic", 3.0, {2: mq_w2, 3: mq_w3},
                             {2: mq_dwdr2, 3: mq_dwdr3}, {2: mq_fac2, 3: mq_fac3}, MORRIS_QUINTIC),
    "wendland_c2": Kernel("wendland_c2", 2.0, {2: wc2_w2, 3: wc2_w3},
                          {2: wc2_dwdr2, 3: wc2_dwdr3}, {2: wc2_fac2, 3: wc2_fac3}, WENDLAND_C2),
}


def get_kernel(name: str) -> Kernel:
    """The kernel record for a case's ``fluid.kernel`` name."""
    return KERNELS[name]
