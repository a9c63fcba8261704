#!/usr/bin/env python3
"""gen_quat_reference.py: writes quat_reference.txt, known values for proto/quat.c from
scipy.spatial.transform.Rotation (Debian's python3-scipy, 1.10.1 when this table was made).

Run with a python3 that has scipy (Debian: apt-get install python3-scipy, then
/usr/bin/python3 tests/data/gen_quat_reference.py); it rewrites the table beside this script.
The unit test test_quat_reference reads the table at run time and needs no scipy.

Format: one case per line, '#' lines are comments; a keyword, then numbers printed with 17
significant digits (exact round trip). Every quaternion is written scalar FIRST (w x y z), as
orientd stores it; scipy's as_quat() is scalar-last, converted here in one place (wxyz()).
  euler SEQ a b c  w x y z          Rotation.from_euler(SEQ, [a, b, c]) (also at gimbal lock)
  to_euler SEQ w x y z  a b c       as_euler(SEQ), only away from gimbal lock (middle angle at
                                    least 1e-3 from its limits): scipy 1.10.1's as_euler is wrong
                                    at gimbal lock in about a third of the cases, so no golden
                                    angles are taken there
  to_matrix w x y z  m00 m01 ... m22   as_matrix(), row-major
  from_matrix m00 ... m22  w x y z     from_matrix() of rotation matrices (random, and pi turns)
  from_rotvec rx ry rz  w x y z        from_rotvec() (|r| up to 2 pi)
  to_rotvec w x y z  rx ry rz          as_rotvec()
  apply w x y z  vx vy vz  ox oy oz    apply(v)
  compose a(4) b(4)  c(4)              (A * B): apply B first, then A; orientd's quat_mul(a, b)
  slerp a(4) b(4) t  r(4)              Slerp([0, 1], [A, B])(t)
  angle a(4) b(4)  theta               (A.inv() * B).magnitude()
"""
import os
import sys

import numpy as np
from scipy.spatial.transform import Rotation, Slerp
import scipy

SEED = 20261214
SEQS = ["XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX", "XYX", "XZX", "YXY", "YZY", "ZXZ", "ZYZ"]
SEQS = SEQS + [s.lower() for s in SEQS]
N = 100  # cases per non-Euler kind
N_EULER = 24  # cases per Euler sequence and direction


def fmt(values):
    return " ".join("%.17g" % float(v) for v in values)


def wxyz(rot):
    x, y, z, w = rot.as_quat()
    return [w, x, y, z]


def from_wxyz(q):
    return Rotation.from_quat([q[1], q[2], q[3], q[0]])


def middle_limits(seq):
    proper = seq[0].lower() == seq[2].lower()
    return (0.0, np.pi) if proper else (-np.pi / 2, np.pi / 2)


def euler_cases(rng, out):
    for seq in SEQS:
        lo, hi = middle_limits(seq)
        for n in range(N_EULER):
            a = rng.uniform(-np.pi, np.pi, 3)
            if n % 6 == 1:
                a[1] = lo  # exactly at gimbal lock
            elif n % 6 == 2:
                a[1] = hi
            elif n % 6 == 3:
                a[1] = rng.choice([lo, hi]) + rng.uniform(-1e-9, 1e-9)
            else:
                a[1] = rng.uniform(lo, hi)
            out.append("euler %s %s  %s" % (seq, fmt(a), fmt(wxyz(Rotation.from_euler(seq, a)))))
        n = 0
        while n < N_EULER:
            r = Rotation.random(random_state=rng)
            e = r.as_euler(seq)
            if min(abs(e[1] - lo), abs(e[1] - hi)) < 1e-3:
                continue  # near gimbal lock: scipy's angles are not golden there
            out.append("to_euler %s %s  %s" % (seq, fmt(wxyz(r)), fmt(e)))
            n += 1


def matrix_cases(rng, out):
    for r in Rotation.random(N, random_state=rng):
        out.append("to_matrix %s  %s" % (fmt(wxyz(r)), fmt(r.as_matrix().ravel())))
    # pi turns and near-pi turns exercise every pivot of Shepperd's method
    special = [np.diag([1.0, -1.0, -1.0]), np.diag([-1.0, 1.0, -1.0]), np.diag([-1.0, -1.0, 1.0])]
    for axis in np.eye(3):
        special.append(Rotation.from_rotvec(axis * (np.pi - 1e-7)).as_matrix())
    special.append(Rotation.from_rotvec(np.array([1.0, 2.0, -3.0]) / np.sqrt(14) * np.pi).as_matrix())
    mats = special + [r.as_matrix() for r in Rotation.random(N, random_state=rng)]
    for m in mats:
        out.append("from_matrix %s  %s" % (fmt(m.ravel()), fmt(wxyz(Rotation.from_matrix(m)))))


def rotvec_cases(rng, out):
    for n in range(N):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        if n % 10 == 0:
            mag = rng.uniform(0, 1e-6)  # near the identity: the series branch
        else:
            mag = rng.uniform(0, 2 * np.pi)
        r = axis * mag
        out.append("from_rotvec %s  %s" % (fmt(r), fmt(wxyz(Rotation.from_rotvec(r)))))
    for n, rot in enumerate(Rotation.random(N, random_state=rng)):
        if n % 10 == 0:  # close to the identity, and close to (not at) pi
            axis = rot.as_rotvec() / rot.magnitude()
            rot = Rotation.from_rotvec(axis * (1e-7 if n % 20 == 0 else np.pi - 1e-7))
        out.append("to_rotvec %s  %s" % (fmt(wxyz(rot)), fmt(rot.as_rotvec())))


def other_cases(rng, out):
    for r in Rotation.random(N, random_state=rng):
        v = rng.normal(size=3) * rng.uniform(0.1, 10)
        out.append("apply %s  %s  %s" % (fmt(wxyz(r)), fmt(v), fmt(r.apply(v))))
    a_all = Rotation.random(N, random_state=rng)
    b_all = Rotation.random(N, random_state=rng)
    for a, b in zip(a_all, b_all):
        out.append("compose %s %s  %s" % (fmt(wxyz(a)), fmt(wxyz(b)), fmt(wxyz(a * b))))
    for n in range(N):
        a = Rotation.random(random_state=rng)
        if n % 5 == 0:  # a small step, the case the daemon's smoothing sees every tick
            b = a * Rotation.from_rotvec(rng.normal(size=3) * 1e-3)
        else:
            b = Rotation.random(random_state=rng)
        t = rng.uniform(0, 1)
        s = Slerp([0.0, 1.0], Rotation.concatenate([a, b]))
        out.append("slerp %s %s %s  %s" % (fmt(wxyz(a)), fmt(wxyz(b)), fmt([t]), fmt(wxyz(s([t])[0]))))
    for n in range(N):
        a = Rotation.random(random_state=rng)
        b = Rotation.random(random_state=rng) if n % 4 else a * Rotation.from_rotvec(rng.normal(size=3) * 1e-5)
        out.append("angle %s %s  %s" % (fmt(wxyz(a)), fmt(wxyz(b)), fmt([(a.inv() * b).magnitude()])))


def main():
    rng = np.random.default_rng(SEED)
    out = [
        "# Known values from scipy.spatial.transform.Rotation, scipy %s, numpy %s, seed %d." % (
            scipy.__version__, np.__version__, SEED),
        "# Made by gen_quat_reference.py (format in its docstring); quaternions scalar first.",
    ]
    euler_cases(rng, out)
    matrix_cases(rng, out)
    rotvec_cases(rng, out)
    other_cases(rng, out)
    path = os.path.join(os.path.dirname(os.path.abspath(__file__)), "quat_reference.txt")
    with open(path, "w") as f:
        f.write("\n".join(out) + "\n")
    print("wrote %d cases to %s" % (len(out) - 2, path), file=sys.stderr)


if __name__ == "__main__":
    main()
