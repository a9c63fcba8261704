"""orient.pose: poses as orientd sends them, and the conversions around them.

orientd's quaternions are scalar first, q = (w, x, y, z), the active rotation v -> q v q*,
composed so that a * b rotates by b first (docs/PROTOCOL.md "Orientations"). scipy's
Rotation.as_quat() and from_quat() are scalar last, (x, y, z, w); so are Unity, Unreal,
Eigen's coeffs() and ROS messages. Convert at that boundary with from_xyzw() and Pose.xyzw,
never by hand:

>>> from_xyzw(0.0, 0.0, 0.7071067812, 0.7071067812)     # scipy's (x, y, z, w) of 90 deg about z
(0.7071067812, 0.0, 0.0, 0.7071067812)
>>> Pose(q=(0.7071067812, 0.0, 0.0, 0.7071067812)).xyzw
(0.0, 0.0, 0.7071067812, 0.7071067812)

A Pose holds numbers only; nothing in this module talks to the network.
"""
import math

__all__ = ["Pose", "from_xyzw", "to_xyzw", "qmul", "qconj", "qrotate"]

IDENTITY = (1.0, 0.0, 0.0, 0.0)
ORIGIN = (0.0, 0.0, 0.0)


def _floats(v, n, what):
    """v as a tuple of n floats, or ValueError."""
    t = tuple(float(c) for c in v)
    if len(t) != n:
        raise ValueError("%s needs %d numbers, got %d" % (what, n, len(t)))
    return t


def from_xyzw(*xyzw):
    """A scalar-last quaternion (x, y, z, w), as scipy's Rotation.as_quat() gives, as orientd's
    scalar-first (w, x, y, z). Takes four numbers or one sequence of four (a list, a tuple, a
    numpy array).

    >>> from_xyzw([0.5, 0.5, 0.5, 0.5])
    (0.5, 0.5, 0.5, 0.5)
    >>> from_xyzw(1, 0, 0, 0)                # 180 degrees about x
    (0.0, 1.0, 0.0, 0.0)
    """
    if len(xyzw) == 1:
        xyzw = xyzw[0]
    x, y, z, w = _floats(xyzw, 4, "from_xyzw")
    return (w, x, y, z)


def to_xyzw(q):
    """orientd's (w, x, y, z) as the scalar-last (x, y, z, w) of scipy's Rotation.from_quat().

    >>> to_xyzw((0.0, 1.0, 0.0, 0.0))
    (1.0, 0.0, 0.0, 0.0)
    """
    w, x, y, z = _floats(q, 4, "to_xyzw")
    return (x, y, z, w)


def qmul(a, b):
    """The Hamilton product a * b of (w, x, y, z) quaternions: b first, then a."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw)


def qconj(q):
    """The conjugate of q: the inverse rotation of a unit quaternion."""
    # 0.0 - c rather than -c, so that a zero component stays 0.0 and never prints as -0.0.
    return (q[0], 0.0 - q[1], 0.0 - q[2], 0.0 - q[3])


def qrotate(q, v):
    """Vector v rotated by unit quaternion q: the vector part of q (0, v) q*."""
    w, x, y, z = q
    vx, vy, vz = v
    # t = 2 (u x v), v' = v + w t + u x t: two cross products instead of two products.
    tx = 2.0 * (y * vz - z * vy)
    ty = 2.0 * (z * vx - x * vz)
    tz = 2.0 * (x * vy - y * vx)
    return (vx + w * tx + (y * tz - z * ty),
            vy + w * ty + (z * tx - x * tz),
            vz + w * tz + (x * ty - y * tx))


def _normalized(q):
    n = math.sqrt(sum(c * c for c in q))
    return tuple(c / n for c in q) if n > 0 else IDENTITY


class Pose:
    """A pose: orientation q = (w, x, y, z) and position p = (x, y, z) in metres.

    What the fields mean depends on where the pose came from:

    - Client.get(): q and p are the object's broadcast (smoothed) *local* pose, in its
      parent's frame; world_q/world_p its world pose; target/target_p what was last set;
      omega/vel its world velocities; children, age (s since the last update), updates, mode;
      the smoothing in effect: tau_ms, delay_ms (ms), delay_auto (True when the delay
      adapts), and with delay_auto, once measured, interval_ms and spread_ms.
    - Client.lookup(frm, to): the pose of `to` in the frame of `frm` (parent is frm, name is
      to, t the daemon's clock).
    - Subscription.world and frames: the pose the frames carry, world or local as subscribed;
      parent as last sent; omega/vel with velocity=True, else None.

    Fields that a source does not give are None (omega and vel, get()'s extras, and those an
    older daemon's get() lacks). Poses are immutable and compare equal when every field is
    equal.

    >>> Pose(q=(1, 0, 0, 0), p=(1, 2, 3)).apply((1, 0, 0))
    (2.0, 2.0, 3.0)
    """

    __slots__ = ("name", "q", "p", "parent", "omega", "vel", "t", "target", "target_p",
                 "world_q", "world_p", "children", "age", "updates", "mode", "tau_ms",
                 "delay_ms", "delay_auto", "interval_ms", "spread_ms")

    def __init__(self, q=IDENTITY, p=ORIGIN, parent=None, omega=None, vel=None, name=None,
                 t=None, target=None, target_p=None, world_q=None, world_p=None,
                 children=None, age=None, updates=None, mode=None, tau_ms=None, delay_ms=None,
                 delay_auto=None, interval_ms=None, spread_ms=None):
        s = object.__setattr__
        s(self, "q", _floats(q, 4, "q"))
        s(self, "p", _floats(p, 3, "p"))
        s(self, "parent", parent)
        s(self, "omega", None if omega is None else _floats(omega, 3, "omega"))
        s(self, "vel", None if vel is None else _floats(vel, 3, "vel"))
        s(self, "name", name)
        s(self, "t", t)
        s(self, "target", None if target is None else _floats(target, 4, "target"))
        s(self, "target_p", None if target_p is None else _floats(target_p, 3, "target_p"))
        s(self, "world_q", None if world_q is None else _floats(world_q, 4, "world_q"))
        s(self, "world_p", None if world_p is None else _floats(world_p, 3, "world_p"))
        s(self, "children", children)
        s(self, "age", age)
        s(self, "updates", updates)
        s(self, "mode", mode)
        s(self, "tau_ms", tau_ms)
        s(self, "delay_ms", delay_ms)
        s(self, "delay_auto", delay_auto)
        s(self, "interval_ms", interval_ms)
        s(self, "spread_ms", spread_ms)

    def __setattr__(self, name, value):
        raise AttributeError("Pose is immutable")

    def _key(self):
        return tuple(getattr(self, f) for f in self.__slots__)

    def __eq__(self, other):
        if not isinstance(other, Pose):
            return NotImplemented
        return self._key() == other._key()

    def __hash__(self):
        return hash(self._key())

    def __repr__(self):
        parts = []
        if self.name is not None:
            parts.append("name=%r" % (self.name,))
        parts.append("q=%r" % (self.q,))
        parts.append("p=%r" % (self.p,))
        for f in ("parent", "omega", "vel"):
            v = getattr(self, f)
            if v is not None:
                parts.append("%s=%r" % (f, v))
        return "Pose(%s)" % ", ".join(parts)

    @property
    def xyzw(self):
        """q scalar last, (x, y, z, w): what scipy's Rotation.from_quat() expects."""
        return to_xyzw(self.q)

    def as_matrix(self):
        """The 4x4 homogeneous transform [[R, p], [0, 0, 0, 1]] as nested lists (rows), R the
        rotation matrix of q (normalized first). It maps a point from the pose's own frame to
        the frame the pose is expressed in (the parent's, or the world's).

        >>> m = Pose(q=(0.7071067812, 0, 0, 0.7071067812), p=(1, 2, 3)).as_matrix()
        >>> [[round(c, 9) for c in row] for row in m]
        [[0.0, -1.0, 0.0, 1.0], [1.0, 0.0, 0.0, 2.0], [0.0, 0.0, 1.0, 3.0], [0.0, 0.0, 0.0, 1.0]]
        """
        w, x, y, z = _normalized(self.q)
        r = [[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
             [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
             [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]]
        # Rounding leaves about 1e-16 where an entry is exactly 0: written as 0.0.
        rows = [[_clean(c) for c in row] + [self.p[i]] for i, row in enumerate(r)]
        return rows + [[0.0, 0.0, 0.0, 1.0]]

    def apply(self, point):
        """point (x, y, z) from this pose's frame into the frame it is expressed in:
        rotate(q, point) + p."""
        r = qrotate(_normalized(self.q), _floats(point, 3, "point"))
        return tuple(_clean(a + b) for a, b in zip(r, self.p))

    def inverse(self):
        """The inverse transform (q*, -rotate(q*, p)); name and parent are dropped."""
        c = qconj(_normalized(self.q))
        return Pose(q=c, p=tuple(-v for v in qrotate(c, self.p)))

    def __mul__(self, other):
        """self * other: other's pose (expressed in self's frame) composed onto self, as a
        child's world pose is its parent's world pose times its local pose. Only q and p are
        composed; the result has other's name and self's parent."""
        if not isinstance(other, Pose):
            return NotImplemented
        q = _normalized(qmul(self.q, other.q))
        p = tuple(a + b for a, b in zip(self.p, qrotate(self.q, other.p)))
        return Pose(q=q, p=p, name=other.name, parent=self.parent)


def _clean(v, eps=1e-12):
    """v, with a magnitude below eps (rounding noise after normalizing) made 0.0, and -0.0
    made 0.0: so that printed matrices and points read as the numbers meant."""
    return 0.0 if abs(v) < eps else v
