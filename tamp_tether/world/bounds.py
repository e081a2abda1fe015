"""How far a body can move along a straight joint-space move: upper bounds through
the kinematic chain (for certifying clearance between two checked configurations).

A body is bounded by a ball (centre ``c``, radius ``r``) rigid with one joint J.
When the joints go from q_a to q_b on a straight line, every point of the ball moves
at most ``sum_j |dq_j| L_j`` over the joints j from the root to J, where ``L_j``
bounds the point's distance from joint j's axis during the move (1 for a prismatic
joint). At q_a that distance is at most ``|(c - o_j) x u_j| + r`` (joint j's origin
``o_j`` and axis ``u_j``); during the move it grows by at most the ball's and the
joint's displacement (each at most the configuration-independent bound below) and
by the distance times the angle the axis turns (at most the ancestors' ``|dq|``).
For a long move those second-order terms can exceed the configuration-independent
bound, which is then taken instead.

The configuration-independent bound (:meth:`ChainBounds.loose`) takes for ``L_j``
the sum of the joint placements' offsets from j to J plus ``|c - o_J| + r``: the
distance from o_j to any point of the ball along the chain, whatever the joints.

Along the move the displacement from q_a grows at most linearly (the joint rates are
constant), which lets a clearance measured at both ends bound the clearance in
between (:func:`interval_lower_bound`).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

_AXES = {"JointModelRX": 0, "JointModelRY": 1, "JointModelRZ": 2}
_PRISMATIC = ("JointModelPX", "JointModelPY", "JointModelPZ")


def corners(geometry, T_parent_shape: NDArray[np.float64]) -> NDArray[np.float64]:
    """The 8 corners of a coal shape's local bounding box placed at ``T_parent_shape``
    (their convex hull holds the shape)."""
    if geometry.aabb_local is None:
        geometry.computeLocalAABB()
    lo, hi = np.asarray(geometry.aabb_local.min_), np.asarray(geometry.aabb_local.max_)
    pts = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                    for z in (lo[2], hi[2])])
    T = np.asarray(T_parent_shape)
    return pts @ T[:3, :3].T + T[:3, 3]


def ball(points: NDArray[np.float64]) -> tuple[NDArray[np.float64], float]:
    """A ball holding ``points``: their bounding box's centre and the farthest point's
    distance from it."""
    c = (points.min(axis=0) + points.max(axis=0)) / 2.0
    return c, float(np.max(np.linalg.norm(points - c, axis=1)))


class ChainBounds:
    """Displacement bounds for balls rigid with the joints of a Pinocchio model whose
    joints are one-axis revolute (about x, y or z) or prismatic."""

    def __init__(self, model: pin.Model) -> None:
        self.model = model
        self._data = model.createData()
        nv = self.nv = model.nv
        self._v_joint = np.zeros(nv, dtype=np.int64)  # velocity index -> joint id
        self._axis = np.zeros(nv, dtype=np.int64)  # its axis in the joint frame (-1: prismatic)
        self._support = np.zeros((model.njoints, nv), dtype=bool)
        self._reach = np.zeros((model.njoints, nv))  # loose: |o_j -> o_J| along the chain
        # per joint in the model's order (parents first): id, parent, placement in the
        # parent, configuration index, axis (0-2 revolute about x-z; -1-k prismatic
        # along k)
        self._chain = []
        for j in range(1, model.njoints):
            jm = model.joints[j]
            kind = jm.shortname()
            if jm.nv != 1 or (kind not in _AXES and kind not in _PRISMATIC):
                raise ValueError(f"motion bounds: joint {model.names[j]} of kind {kind} "
                                 "(only one-axis revolute and prismatic joints)")
            self._v_joint[jm.idx_v] = j
            self._axis[jm.idx_v] = _AXES.get(kind, -1)
            axis = _AXES[kind] if kind in _AXES else -1 - _PRISMATIC.index(kind)
            self._chain.append((j, int(model.parents[j]), model.jointPlacements[j].homogeneous,
                                jm.idx_q, axis))
        for J in range(model.njoints):
            chain = [int(j) for j in model.supports[J]][1:]  # from the root to J
            reach = 0.0
            for j in reversed(chain):
                jm = model.joints[j]
                self._support[J, jm.idx_v] = True
                self._reach[J, jm.idx_v] = reach
                if self._axis[jm.idx_v] < 0:  # a prismatic joint stretches the chain
                    reach += max(abs(model.lowerPositionLimit[jm.idx_q]),
                                 abs(model.upperPositionLimit[jm.idx_q]))
                reach += float(np.linalg.norm(model.jointPlacements[j].translation))
        self._revolute = self._axis >= 0
        # per joint J: the velocity indices of the joints from the root to J, in that
        # order (padded with nv, a joint that never moves), and their loose reach
        chains = [[model.joints[int(j)].idx_v for j in model.supports[J]][1:]
                  for J in range(model.njoints)]
        depth = max(1, max(len(c) for c in chains))
        self._chain_v = np.full((model.njoints, depth), nv, dtype=np.int64)
        self._chain_reach = np.zeros((model.njoints, depth))
        for J, c in enumerate(chains):
            self._chain_v[J, :len(c)] = c
            self._chain_reach[J, :len(c)] = self._reach[J, c]

    def shared(self, ja: int, jb: int) -> int:
        """How many joints carry both joint ja and joint jb: the first that many of
        either's chain from the root (:meth:`moved`'s ``still``)."""
        return int((self._support[ja] & self._support[jb]).sum())

    def step(self, q_a: NDArray[np.float64], q_b: NDArray[np.float64]) -> NDArray[np.float64]:
        """|dq| of the straight move q_a -> q_b over the velocity indices."""
        return np.abs(pin.difference(self.model, q_a, q_b))

    def frames(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """Every joint's placement in the world at q (4 x 4 each, by joint id); for
        (K, nq) configurations, (K, joints, 4, 4): the model's forward kinematics, all
        configurations at once (each joint's placement in its parent, then its turn
        about or shift along its axis)."""
        Q = np.asarray(q, dtype=float)
        if Q.ndim == 1 or len(Q) < 4:  # (a few: Pinocchio's, one by one, is faster)
            out = []
            for x in np.atleast_2d(Q):
                pin.forwardKinematics(self.model, self._data, x)
                out.append(np.array([M.homogeneous for M in self._data.oMi]))
            return out[0] if Q.ndim == 1 else np.array(out)
        K = len(Q)
        out = np.empty((K, self.model.njoints, 4, 4))
        out[:, 0] = np.eye(4)
        for j, parent, P, iq, axis in self._chain:
            T = out[:, parent] @ P
            x = Q[:, iq]
            if axis < 0:  # prismatic along ``-axis - 1``
                T[:, :3, 3] += T[:, :3, -axis - 1] * x[:, None]
            else:  # revolute: the two other axes turn, b towards c
                b, c = (axis + 1) % 3, (axis + 2) % 3
                cos, sin = np.cos(x)[:, None], np.sin(x)[:, None]
                B, C = T[:, :3, b].copy(), T[:, :3, c].copy()
                T[:, :3, b] = cos * B + sin * C
                T[:, :3, c] = cos * C - sin * B
            out[:, j] = T
        return out

    def loose(self, joints: NDArray[np.int64], offsets: NDArray[np.float64],
              dq: NDArray[np.float64]) -> NDArray[np.float64]:
        """Configuration-independent bounds for balls rigid with ``joints`` whose points
        lie within ``offsets`` [m] of their joint's origin."""
        return self.loose_levers(joints, offsets) @ dq

    def loose_levers(self, joints: NDArray[np.int64], offsets: NDArray[np.float64],
                     cols: NDArray[np.int64] | slice = slice(None)) -> NDArray[np.float64]:
        """The lever matrix of :meth:`loose` (balls x velocity indices; ``cols``: only
        those velocity indices)."""
        sup, rev = self._support[joints][:, cols], self._revolute[cols]
        lever = self._reach[joints][:, cols] + offsets[:, None] * (sup & rev)
        return np.where(sup & ~rev, 1.0, lever)

    def moved(self, Ts: NDArray[np.float64], joints: NDArray[np.int64],
              centres: NDArray[np.float64], radii: NDArray[np.float64],
              dq: NDArray[np.float64], still: NDArray[np.int64] | None = None
              ) -> NDArray[np.float64]:
        """Bounds [m] on how far any point of each ball (rigid with joint ``joints[i]``,
        centre ``centres[i]`` in the world at the move's start, where the joints'
        placements are ``Ts`` (:meth:`frames`), radius ``radii[i]``) moves over the
        straight move by ``dq``.

        Also for K moves at once: ``Ts`` (K, joints, 4, 4), ``centres`` (K, n, 3),
        ``dq`` (K, nv); then (K, n). ``dq`` may be the joints' path lengths along
        any path (a run of straight moves): the bounds hold for every path whose
        joints travel no farther. ``still`` (n,): per ball, how many joints of its chain
        from the root are taken as not moving (the motion relative to a frame those
        joints carry as well)."""
        if Ts.ndim == 3:
            return self.moved(Ts[None], joints, centres[None], radii, dq[None], still)[0]
        K, n = len(Ts), len(joints)
        if n == 0:
            return np.zeros((K, 0))
        nv = self.nv
        # each ball's chain from the root (n, S) as velocity indices, nv past its end
        chain = self._chain_v[joints]
        d = np.concatenate([dq, np.zeros((K, 1))], axis=1)
        dn = d[:, chain]  # (K, n, S)
        if still is not None:
            dn = np.where(np.arange(chain.shape[1])[None, None] < still[None, :, None], 0.0, dn)
        Tv = Ts[:, self._v_joint]
        origins = np.concatenate([Tv[:, :, :3, 3], np.zeros((K, 1, 3))], axis=1)
        U = np.take_along_axis(Tv[:, :, :3, :3], np.maximum(self._axis, 0)[None, :, None, None],
                               axis=3)[..., 0]  # joint axes (K, nv, 3)
        U = np.concatenate([U, np.zeros((K, 1, 3))], axis=1)
        # each centre's offset from each joint's origin along the ball's chain (K, n, S, 3)
        off = centres[:, :, None, :] - origins[:, chain]
        dist2 = np.einsum("knsi,knsi->kns", off, off)
        along = np.einsum("knsi,knsi->kns", off, U[:, chain])
        perp = np.sqrt(np.maximum(dist2 - along * along, 0.0))  # from each joint's axis
        dist = np.sqrt(dist2)
        own = np.linalg.norm(centres - Ts[:, joints][:, :, :3, 3], axis=2)  # (K, n)
        sup = chain < nv
        rev = np.append(self._revolute, False)[chain]
        loose_lever = np.where(sup & ~rev, 1.0, self._chain_reach[joints][None]
                               + (own + radii)[:, :, None] * rev)
        loose = (loose_lever * dn).sum(axis=2)
        # how far each axis turns: the joints before it on the chain
        turn = np.cumsum(dn, axis=2) - dn
        lever = (perp + radii[None, :, None] + 2.0 * loose[:, :, None]
                 + (dist + radii[None, :, None]) * turn)
        lever = np.where(rev, lever, np.where(sup, 1.0, 0.0))
        # (for a long move the loose one can be less)
        return np.minimum((lever * dn).sum(axis=2), loose)


def interval_lower_bound(d_a, d_b, moved):
    """A lower bound on the distance of two bodies over a straight joint-space move,
    from their distances ``d_a``, ``d_b`` at its ends and a bound ``moved`` on how far
    the two together can move over it (the sum of both bodies' bounds): from each end
    the distance shrinks at most linearly, so it is at least ``max(d_a - tau moved,
    d_b - (1 - tau) moved)`` at ``tau``; the smallest of that over ``tau`` in [0, 1]. An
    end's distance may be a lower bound itself (a pair only known to be farther than
    some distance there). Element-wise on arrays."""
    return np.maximum(np.maximum((d_a + d_b - moved) / 2.0, d_a - moved), d_b - moved)
