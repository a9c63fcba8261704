#!/usr/bin/env python3
"""gen_tree_reference.py: writes tree_reference.txt, known world poses and lookups for orientd's
transform tree (daemon/tree.c, the request path's get and lookup), from
scipy.spatial.transform.Rotation (Debian's python3-scipy, 1.10.1 when this table was made).

Run with a python3 that has scipy (Debian: apt-get install python3-scipy, then
/usr/bin/python3 tests/data/gen_tree_reference.py); it rewrites the table beside this script.
The unit test test_tree (tests/unit/daemon/test_tree.c) reads the table at run time and needs
no scipy.

The model (docs/PROTOCOL.md, daemon/tree.h): an object's local pose (q, p) is in its parent's
frame; its world pose is its parent's world pose composed with it,
    R_world = R_parent_world * R_local,   p_world = p_parent_world + R_parent_world.apply(p_local),
and the pose of B in A's frame (lookup from A to B) is inv(A_world) * B_world:
    R = R_A.inv() * R_B,                  p = R_A.inv().apply(p_B - p_A).

The trees (seed SEED; every random number comes from one numpy Generator):
  chain   one chain of exactly MSG_DEPTH_MAX (32) ancestors: chain/00 (a root) .. chain/32
  tK      random trees (K = 1..4), each object attached under a random earlier one (half the
          time the deepest so far), never below 32 ancestors, so depths reach 32; t1 and t2 with
          positions of at most 10 m (the keep-world checks of test_tree, to 1e-12 m, move
          subtrees between them), t3 and t4 up to 1e3 m
  tiny    a random tree with positions of 1e-12 .. 1e-6 m
  large   a random tree with positions of 1e3 .. 1e4 m (a 1e-9 m check leaves no more room:
          double rounding alone is about 2e-16 |p| per level, see test_tree.c)
  roots   objects without a parent
Positions are log-uniform in magnitude (1e-9 .. 1e3 m in chain and roots, the ranges above
elsewhere) in a random direction. Orientations are uniform random rotations (with either sign
of w), and one in four a chosen one: the identity, a half turn (w = 0 exactly), a turn of
1e-9 rad, a turn within 1e-9 rad of a half turn.

Format: one record per line, '#' lines are comments; words separated by spaces; numbers
printed with 17 significant digits (exact round trip). Every quaternion is written scalar FIRST
(w x y z), as orientd stores it; scipy's as_quat() is scalar-last, converted here in one place
(wxyz()). Quaternions are scipy's normalized ones, so the daemon's codec reads them unchanged
(to rounding).
  obj NAME PARENT  qw qx qy qz  px py pz  Qw Qx Qy Qz  Px Py Pz
        PARENT is '-' for a root; q, p the local pose (what a set sends), Q, P the world pose.
        Objects come parents first: creating them in file order never names a missing parent.
  lookup FROM TO  qw qx qy qz  px py pz
        the pose of TO in FROM's frame: what {"op":"lookup","from":FROM,"to":TO} answers.
  motion NAME  aw ax ay az  apx apy apz  f  Qw Qx Qy Qz  Px Py Pz  Wx Wy Wz  Vx Vy Vz
        every object in motion between two interp samples of its local pose: sample A (the
        pose given here) at daemon time 0 and sample B (its obj pose) at time 1; at fraction f
        of the way (render time f s; test_tree renders at 1.05 - 0.1 s, the default interp
        delay) its local pose is Slerp([0, 1], [A, B])(f) and p_A + f (p_B - p_A), its local
        velocity (parent's frame) (B A^-1).as_rotvec() rad/s and p_B - p_A m/s, and its world
        pose Q, P and world velocity W (rad/s), V (m/s) follow from its ancestors':
            W = W_parent + R_parent_world.apply(omega_local),
            V = V_parent + W_parent x R_parent_world.apply(p_local) + R_parent_world.apply(vel_local)
        (checked here against central differences of the world pose, so the formula is not
        only the daemon's).
"""
import os
import sys

import numpy as np
import scipy
from scipy.spatial.transform import Rotation, Slerp

SEED = 20261215
DEPTH_MAX = 32  # MSG_DEPTH_MAX (proto/msg.h): ancestors an object may have
N_RANDOM_TREES = 4
N_LOOKUPS = 300


def fmt(values):
    return " ".join("%.17g" % float(v) for v in values)


def wxyz(rot):
    x, y, z, w = rot.as_quat()
    return [w, x, y, z]


def random_direction(rng):
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def position(rng, lo_exp, hi_exp):
    """A position of log-uniform magnitude 10^lo_exp .. 10^hi_exp, in a random direction."""
    return random_direction(rng) * 10.0 ** rng.uniform(lo_exp, hi_exp)


def orientation(rng):
    """Mostly uniform random rotations; one in four a chosen hard case."""
    kind = rng.integers(0, 16)
    if kind == 0:
        return Rotation.identity()
    if kind == 1:  # a half turn: w = 0 exactly
        return Rotation.from_quat(list(random_direction(rng)) + [0.0])
    if kind == 2:  # a tiny turn
        return Rotation.from_rotvec(random_direction(rng) * 1e-9)
    if kind == 3:  # within 1e-9 rad of a half turn
        return Rotation.from_rotvec(random_direction(rng) * (np.pi - 1e-9))
    r = Rotation.random(random_state=rng)
    if rng.integers(0, 2):  # the other hemisphere: the same rotation, w of the other sign
        x, y, z, w = r.as_quat()
        r = Rotation.from_quat([-x, -y, -z, -w])
    return r


class Obj:
    def __init__(self, name, parent, rot, p):
        self.name, self.parent, self.rot, self.p = name, parent, rot, np.asarray(p, dtype=float)
        self.depth = 0 if parent is None else parent.depth + 1
        if parent is None:
            self.world_rot, self.world_p = rot, self.p
        else:
            self.world_rot = parent.world_rot * rot
            self.world_p = parent.world_p + parent.world_rot.apply(self.p)


def chain_tree(rng, objs):
    parent = None
    for i in range(DEPTH_MAX + 1):
        o = Obj("chain/%02d" % i, parent, orientation(rng), position(rng, -9, 3))
        objs.append(o)
        parent = o


def random_tree(rng, objs, prefix, n, lo_exp, hi_exp):
    mine = []
    for i in range(n):
        if not mine:
            parent = None
        elif rng.integers(0, 2):
            deepest = max(mine, key=lambda o: o.depth)
            parent = deepest if deepest.depth < DEPTH_MAX else None
        else:
            parent = mine[rng.integers(0, len(mine))]
        if parent is not None and parent.depth >= DEPTH_MAX:
            parent = mine[0]
        o = Obj("%s/%02d" % (prefix, i), parent, orientation(rng), position(rng, lo_exp, hi_exp))
        mine.append(o)
    objs.extend(mine)


RENDER_F = 1.05 - 0.1  # test_tree: samples at 0 and 1 s, a tick at 1.05 s, interp delay 0.1 s


def local_at(a_rot, a_p, b_rot, b_p, f):
    rot = Slerp([0.0, 1.0], Rotation.concatenate([a_rot, b_rot]))([f])[0]
    return rot, a_p + f * (b_p - a_p)


def motions(rng, objs, out):
    """Each object's world pose and velocity between two interp samples (see the docstring)."""
    state = {}  # name -> (world rot, world p, world omega, world vel) at RENDER_F, and at f +- h
    h = 1e-6
    for o in objs:
        a_rot = o.rot * Rotation.from_rotvec(random_direction(rng) * rng.uniform(0, 1))
        a_p = o.p + random_direction(rng) * (0.1 + 0.1 * np.linalg.norm(o.p))
        o.sample_a = (a_rot, a_p)
        omega_l = (o.rot * a_rot.inv()).as_rotvec()
        vel_l = o.p - a_p
        poses = []
        for f in (RENDER_F, RENDER_F - h, RENDER_F + h):
            rot, p = local_at(a_rot, a_p, o.rot, o.p, f)
            if o.parent is None:
                poses.append((rot, p))
            else:
                prot, pp = state[o.parent.name][1][len(poses)]
                poses.append((prot * rot, pp + prot.apply(p)))
        if o.parent is None:
            w, v = omega_l, vel_l
        else:
            (pw, pv), ppose = state[o.parent.name][0], state[o.parent.name][1][0]
            prot = ppose[0]
            r = prot.apply(local_at(a_rot, a_p, o.rot, o.p, RENDER_F)[1])
            w = pw + prot.apply(omega_l)
            v = pv + np.cross(pw, r) + prot.apply(vel_l)
        state[o.name] = ((w, v), poses)
        # the formula against central differences of the world pose
        w_fd = (poses[2][0] * poses[1][0].inv()).as_rotvec() / (2 * h)
        v_fd = (poses[2][1] - poses[1][1]) / (2 * h)
        assert np.linalg.norm(w_fd - w) <= 1e-5 * max(1.0, np.linalg.norm(w)), o.name
        assert np.linalg.norm(v_fd - v) <= 1e-5 * max(1.0, np.linalg.norm(v)), o.name
        rot, p = poses[0]
        out.append("motion %s  %s  %s  %s  %s  %s  %s  %s" % (
            o.name, fmt(wxyz(a_rot)), fmt(a_p), fmt([RENDER_F]), fmt(wxyz(rot)), fmt(p), fmt(w),
            fmt(v)))


def lookups(rng, objs, out):
    pairs = []
    names = {o.name: o for o in objs}
    chain = [o for o in objs if o.name.startswith("chain/")]
    pairs.append((chain[0], chain[-1]))  # the whole chain, both ways
    pairs.append((chain[-1], chain[0]))
    pairs.append((chain[-1], chain[-1]))  # an object in its own frame: the identity
    pairs.append((names["t1/00"], names["t2/00"]))  # across trees
    while len(pairs) < N_LOOKUPS:
        a = objs[rng.integers(0, len(objs))]
        b = objs[rng.integers(0, len(objs))]
        pairs.append((a, b))
    for a, b in pairs:
        inv = a.world_rot.inv()
        rot = inv * b.world_rot
        p = inv.apply(b.world_p - a.world_p)
        out.append("lookup %s %s  %s  %s" % (a.name, b.name, fmt(wxyz(rot)), fmt(p)))


def main():
    rng = np.random.default_rng(SEED)
    objs = []
    chain_tree(rng, objs)
    for k in range(1, N_RANDOM_TREES + 1):  # t1, t2 metre-scale (test_tree moves subtrees
        random_tree(rng, objs, "t%d" % k, 60, -9, 1 if k <= 2 else 3)  # between them to 1e-12)
    random_tree(rng, objs, "tiny", 40, -12, -6)
    random_tree(rng, objs, "large", 40, 3, 4)
    for i in range(8):
        objs.append(Obj("roots/%d" % i, None, orientation(rng), position(rng, -9, 3)))
    assert max(o.depth for o in objs) == DEPTH_MAX
    out = [
        "# Known world poses and lookups of the transform tree from scipy.spatial.transform."
        "Rotation,",
        "# scipy %s, numpy %s, seed %d. Made by gen_tree_reference.py (format in its docstring):"
        % (scipy.__version__, np.__version__, SEED),
        "#   obj NAME PARENT|-  q(wxyz) p(xyz)  world_q(wxyz) world_p(xyz)   (parents first)",
        "#   lookup FROM TO  q(wxyz) p(xyz)   (the pose of TO in FROM's frame)",
        "#   motion NAME  sample_a_q(wxyz) sample_a_p(xyz)  f  world_q world_p world_omega world_vel",
        "# Quaternions scalar first.",
    ]
    for o in objs:
        out.append("obj %s %s  %s  %s  %s  %s" % (
            o.name, o.parent.name if o.parent else "-", fmt(wxyz(o.rot)), fmt(o.p),
            fmt(wxyz(o.world_rot)), fmt(o.world_p)))
    lookups(rng, objs, out)
    motions(rng, objs, out)
    path = os.path.join(os.path.dirname(os.path.abspath(__file__)), "tree_reference.txt")
    with open(path, "w") as f:
        f.write("\n".join(out) + "\n")
    print("wrote %d objects (deepest %d ancestors) and %d lookups to %s" % (
        len(objs), max(o.depth for o in objs), N_LOOKUPS, path), file=sys.stderr)


if __name__ == "__main__":
    main()
