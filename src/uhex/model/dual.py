"""Forward-mode dual numbers over numpy arrays.

A :class:`Dual` carries a value and its partial derivatives with respect to the
finger joint angles (q_MCP, q_PIP).  Pushing duals through the closed-form
construction of the linkage gives the exact derivatives of l_OA, and so the
virtual-work torques, without finite differences.
"""
from __future__ import annotations

import numpy as np

N_SEEDS = 2  # derivatives with respect to q_MCP and q_PIP


class Dual:
    """A value ``v`` (any shape) and its gradient ``d`` (shape ``v.shape + (seeds,)``, by default 2 seeds).

    Zero seeds (``d`` of shape ``v.shape + (0,)``) carry the values alone, at a fraction of the
    cost, with the same values bit for bit (a value never depends on the derivatives).
    """

    __slots__ = ("v", "d")
    __array_ufunc__ = None  # let numpy arrays defer to Dual's reflected operators

    def __init__(self, v, d=None):
        self.v = np.asarray(v, dtype=float)
        self.d = np.zeros(self.v.shape + (N_SEEDS,)) if d is None else d

    @staticmethod
    def lift(x) -> "Dual":
        return x if isinstance(x, Dual) else Dual(x)

    def __add__(self, o):
        if not isinstance(o, Dual):  # a constant shifts the value only
            return Dual(self.v + o, np.broadcast_to(self.d, np.broadcast_shapes(np.shape(o), self.v.shape) + self.d.shape[-1:]))
        return Dual(self.v + o.v, self.d + o.d)

    __radd__ = __add__

    def __sub__(self, o):
        if not isinstance(o, Dual):
            return self + (-np.asarray(o, dtype=float))
        return Dual(self.v - o.v, self.d - o.d)

    def __rsub__(self, o):
        return (-self) + o

    def __neg__(self):
        return Dual(-self.v, -self.d)

    def __mul__(self, o):
        if not isinstance(o, Dual):  # a constant scales value and derivatives alike
            o = np.asarray(o, dtype=float)
            return Dual(self.v * o, self.d * o[..., None])
        return Dual(self.v * o.v, self.d * o.v[..., None] + o.d * self.v[..., None])

    __rmul__ = __mul__

    def _constant(self, o) -> "Dual":
        """A constant as a dual with this dual's seeds (zero derivatives)."""
        o = np.asarray(o, dtype=float)
        return Dual(o, np.zeros(o.shape + self.d.shape[-1:]))

    def __truediv__(self, o):
        o = o if isinstance(o, Dual) else self._constant(o)
        q = self.v / o.v
        return Dual(q, (self.d - o.d * q[..., None]) / o.v[..., None])

    def __rtruediv__(self, o):
        return self._constant(o) / self


def sin(x: Dual) -> Dual:
    return Dual(np.sin(x.v), x.d * np.cos(x.v)[..., None])


def cos(x: Dual) -> Dual:
    return Dual(np.cos(x.v), -x.d * np.sin(x.v)[..., None])


def sqrt_clamped(x: Dual) -> tuple[Dual, np.ndarray]:
    """√max(x, 0) and the deficit √max(−x, 0).

    A negative argument means the loop does not close: the construction goes on
    with a zero root (so the graded violation stays defined) and the derivative
    there is set to 0 instead of infinity.
    """
    ok = x.v > 0
    root = np.sqrt(np.where(ok, x.v, 0.0))
    safe = np.where(ok, root, 1.0)
    d = np.where(ok[..., None], x.d / (2.0 * safe[..., None]), 0.0)
    return Dual(root, d), np.sqrt(np.maximum(-x.v, 0.0))


def atan2(y: Dual, x: Dual) -> Dual:
    r2 = x.v * x.v + y.v * y.v
    r2 = np.where(r2 > 0, r2, 1.0)
    return Dual(np.arctan2(y.v, x.v), (y.d * x.v[..., None] - x.d * y.v[..., None]) / r2[..., None])


class Vec:
    """A planar point or vector whose coordinates are duals."""

    __slots__ = ("x", "y")

    def __init__(self, x, y):
        self.x = Dual.lift(x)
        self.y = Dual.lift(y)

    def __add__(self, o: "Vec") -> "Vec":
        return Vec(self.x + o.x, self.y + o.y)

    def __sub__(self, o: "Vec") -> "Vec":
        return Vec(self.x - o.x, self.y - o.y)

    def scale(self, k) -> "Vec":
        return Vec(self.x * k, self.y * k)

    def dot(self, o: "Vec") -> Dual:
        return self.x * o.x + self.y * o.y

    def norm2(self) -> Dual:
        return self.dot(self)

    def left_normal(self) -> "Vec":
        """The vector turned +90° (to the left of its direction)."""
        return Vec(-self.y, self.x)

    def angle(self) -> Dual:
        return atan2(self.y, self.x)

    def value(self) -> np.ndarray:
        """Plain coordinates, shape ``(..., 2)``."""
        return np.stack([self.x.v, self.y.v], axis=-1)


def unit(phi: Dual) -> Vec:
    """e(φ) = (cos φ, sin φ)."""
    return Vec(cos(phi), sin(phi))


def normal(phi: Dual) -> Vec:
    """n(φ) = (−sin φ, cos φ)."""
    return Vec(-sin(phi), cos(phi))
