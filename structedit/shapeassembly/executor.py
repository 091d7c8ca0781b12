"""Executing ShapeAssembly programs: cuboids placed by attach / squeeze / reflect / translate.

A re-implementation in numpy float64 of the semantics of the original executor (Jones et al. 2020),
written from the project's fact sheet, quirks included, so its outputs match the original's to
about 1e-5: the attach rule depends on how many attachments a cuboid has (first: translate; second:
scale one dim and rotate about the first point, or, for aligned cuboids, close gaps of 5% or more);
reflect and translate replay the source's own moves; each block runs in its own bbox frame, is
flipped when it expands a reflected copy, and is placed on its parent cuboid with only the dims
scaled. Frames are right-handed, y up; units are the program's (nothing is normalised here).

Each executed program is a tree of ``ExecNode``: the root (the world box), one node per placed
sub-program cuboid, and the leaf cuboids. ``ExecutedProgram.leaves`` lists the leaves in the
original's output order (blocks breadth-first, creation order within a block).
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .program import BBOX, AXES, Attach, Block, Declaration, Program, ProgramError, Reflect, Squeeze, Translate, \
    read_program

SCALE_EPS = 1e-4  # "nothing to do" thresholds of the second attach
GAP_FRACTION = 0.05  # aligned gap closing ignores gaps below this fraction of the largest dim
ORIENT_EPS = 0.01
COS_THRESHOLD = 0.9
_HEIGHT, _WIDTH, _LENGTH = 1, 2, 0
SCALE_ORDER = (_HEIGHT, _WIDTH, _LENGTH)  # the order in which dims are tried when scaling
FACE_POINTS = {  # face: (axis, local coordinate of the face on that axis)
    "right": (0, 1.0), "left": (0, 0.0), "top": (1, 1.0), "bot": (1, 0.0), "front": (2, 1.0), "back": (2, 0.0),
}
OPPOSITE = {"right": "left", "left": "right", "top": "bot", "bot": "top", "front": "back", "back": "front"}
_GRID = np.stack(np.meshgrid(*[np.linspace(0, 1, 10)] * 3, indexing="ij"), -1).reshape(-1, 3)[:, ::-1]  # (1000, 3)


@dataclass
class _Entry:
    """An attachment as one cuboid stores it: its own local point, the world point then, the other cuboid."""

    point: np.ndarray
    world: np.ndarray
    other: "_Cuboid"


@dataclass(eq=False)
class _Cuboid:
    """Execution state of one cuboid: dims (l, h, w), centre, rotation with columns (r, t, f)."""

    name: str
    dims: np.ndarray
    aligned: bool
    center: np.ndarray = field(default_factory=lambda: np.zeros(3))
    rot: np.ndarray = field(default_factory=lambda: np.eye(3))
    atts: list[_Entry] = field(default_factory=list)
    moves: list[_Entry] = field(default_factory=list)
    parent: "_Cuboid | None" = None
    parent_axis: int | None = None
    made_by: str | None = None  # "reflect" | "translate" for copies

    def world(self, q: np.ndarray) -> np.ndarray:
        """Local unit coordinates (3,) or (N, 3) -> world points."""
        return self.center + ((np.asarray(q) - 0.5) * self.dims) @ self.rot.T

    def local(self, g: np.ndarray) -> np.ndarray:
        """World points -> local unit coordinates (unclamped)."""
        frame = self.rot * self.dims  # columns l r, h t, w f
        return np.linalg.solve(frame, (np.asarray(g) - self.world(np.zeros(3))).T).T

    def change_vector(self, q: np.ndarray, dim: int) -> np.ndarray:
        """How fast the world point of ``q`` moves per unit of ``dim``, the centre fixed."""
        return (q[dim] - 0.5) * self.rot[:, dim]

    def corners(self) -> np.ndarray:
        return self.world(_GRID[[0, 9, 90, 99, 900, 909, 990, 999]])

    def samples(self) -> np.ndarray:
        """(1000, 3) points of the 10^3 volume grid, x fastest."""
        r = self.rot[:, 0] / (np.linalg.norm(self.rot[:, 0]) + 1e-8)
        t = self.rot[:, 1] / (np.linalg.norm(self.rot[:, 1]) + 1e-8)
        frame = np.stack([r, t, np.cross(r, t)], axis=1)
        return self.center + ((_GRID - 0.5) * self.dims) @ frame.T


@dataclass
class PlacedCuboid:
    """A cuboid in world space.

    center : (3,); size : (3,) full extents along its own axes (l, h, w);
    axes : (3, 3) with columns xdir, ydir, zdir (right, top, front), a proper rotation.
    block : the block it was made in; name : its name there; path : cuboid names from the root block;
    made_by : "reflect" | "translate" for copies, else None; source : the copied cuboid's name;
    flip : the axis ("X", "Y", "Z") its block was flipped about, or None.
    """

    name: str
    block: str
    center: np.ndarray
    size: np.ndarray
    axes: np.ndarray
    path: tuple[str, ...] = ()
    made_by: str | None = None
    source: str | None = None
    flip: str | None = None


@dataclass
class ExecNode:
    """A node of the executed hierarchy: a leaf cuboid, or a sub-program (``program`` is its block)."""

    cuboid: PlacedCuboid
    program: str | None = None
    children: list["ExecNode"] = field(default_factory=list)

    @property
    def is_leaf(self) -> bool:
        return self.program is None


@dataclass
class ExecutedProgram:
    """The executed tree (``root.cuboid`` is the world box) and its leaves in output order."""

    root: ExecNode
    leaves: list[PlacedCuboid]
    source: str = "<program>"


def execute_file(path: str | Path) -> ExecutedProgram:
    """Read and execute a program file. Raises ``ProgramError`` naming the file and line."""
    return execute_program(read_program(path))


def execute_program(program: Program) -> ExecutedProgram:
    """Execute every block breadth-first and place it on its parent cuboid."""
    dims = np.array(program.root.bbox.dims)
    world = PlacedCuboid(BBOX, program.root.name, np.zeros(3), dims, np.eye(3))
    root = ExecNode(world, program.root.name)
    leaves: list[PlacedCuboid] = []
    queue = deque([(program.root, world, None, root)])
    while queue:
        block, parent, flip, node = queue.popleft()
        cuboids = BlockRun(program, block).run()
        if flip is not None:
            _flip(cuboids, flip)
        bbox_dims = np.array(block.bbox.dims)
        for cuboid in cuboids:
            placed = _place(cuboid, parent, bbox_dims, block.name, flip)
            sub = _expands_to(program, cuboid)
            if sub is None:
                leaves.append(placed)
                node.children.append(ExecNode(placed))
                continue
            child = ExecNode(placed, sub)
            node.children.append(child)
            child_flip = cuboid.parent_axis if cuboid.made_by == "reflect" else None
            queue.append((program.blocks[sub], placed, child_flip, child))
    for leaf in leaves:
        if not (np.isfinite(leaf.center).all() and np.isfinite(leaf.size).all() and np.isfinite(leaf.axes).all()):
            raise program.fail(program.blocks[leaf.block].line,
                               f"block {leaf.block}: cuboid {leaf.name} ends with non-finite numbers")
    return ExecutedProgram(root, leaves, program.source)


def _expands_to(program: Program, cuboid: _Cuboid) -> str | None:
    """The block a cuboid expands to (copies take their source's), or None for a leaf."""
    while cuboid.parent is not None:
        cuboid = cuboid.parent
    return cuboid.name if cuboid.name.startswith("Program_") and cuboid.name in program.blocks else None


def _flip(cuboids: list["_Cuboid"], axis: int) -> None:
    """Mirror the regions of a block's cuboids about its plane normal to ``axis`` (frames turn 180 degrees)."""
    sign = -np.ones(3)
    sign[axis] = 1.0
    for c in cuboids:
        c.center = c.center.copy()
        c.center[axis] = -c.center[axis]
        c.rot = c.rot * sign[:, None]


def _place(cuboid: _Cuboid, parent: PlacedCuboid, bbox_dims: np.ndarray, block: str, flip: int | None) -> PlacedCuboid:
    """Local block result -> world: dims scaled by parent/bbox dims, positions only rotated and moved."""
    return PlacedCuboid(
        name=cuboid.name, block=block,
        center=parent.axes @ cuboid.center + parent.center,
        size=cuboid.dims * (parent.size / bbox_dims),
        axes=parent.axes @ cuboid.rot,
        path=parent.path + (cuboid.name,),
        made_by=cuboid.made_by,
        source=cuboid.parent.name if cuboid.parent is not None else None,
        flip=None if flip is None else AXES[flip])


class BlockRun:
    """One block executed in its own frame (bbox at the origin, axis-aligned); ``run()`` gives its cuboids."""

    def __init__(self, program: Program, block: Block):
        self.program = program
        self.block = block
        self.bbox = _Cuboid(BBOX, np.array(block.bbox.dims), True)
        self.cuboids: dict[str, _Cuboid] = {BBOX: self.bbox}
        self.line = block.bbox.line

    def run(self) -> list[_Cuboid]:
        """Execute the statements in order; the non-bbox cuboids in creation order."""
        for statement in self.block.statements:
            self.line = statement.line
            if isinstance(statement, Declaration):
                self.declare(statement)
            elif isinstance(statement, Attach):
                self.attach(self.get(statement.mover), self.get(statement.target),
                            np.array(statement.a), np.array(statement.b))
            elif isinstance(statement, Squeeze):
                self.squeeze(statement)
            elif isinstance(statement, Reflect):
                self.reflect(self.get(statement.source), AXES.index(statement.axis))
            else:
                self.translate(statement)
        return [c for name, c in self.cuboids.items() if name != BBOX]

    def fail(self, reason: str) -> ProgramError:
        return self.program.fail(self.line, f"block {self.block.name}: {reason}")

    def get(self, name: str) -> _Cuboid:
        try:
            return self.cuboids[name]
        except KeyError:
            raise self.fail(f"no cuboid {name} (not declared above this line)") from None

    def declare(self, d: Declaration) -> None:
        if d.name in self.cuboids:
            raise self.fail(f"cuboid {d.name} is declared twice")
        self.cuboids[d.name] = _Cuboid(d.name, np.array(d.dims), d.aligned)

    # -- attach and its rules ---------------------------------------------------------------------

    def attach(self, a: _Cuboid, b: _Cuboid, qa: np.ndarray, qb: np.ndarray) -> None:
        """Move ``a`` so that its point ``qa`` meets ``b``'s point ``qb`` (``b`` never moves)."""
        if a is self.bbox:
            raise self.fail("bbox cannot be moved")
        if a is b:
            raise self.fail(f"cuboid {a.name} is attached to itself")
        g = b.world(qb)
        b.atts.append(_Entry(qb, g, a))
        k = len(a.atts)
        if k == 0:
            a.center = a.center + (g - a.world(qa))
        elif a.aligned:
            self._close_gap(a, b)
        elif k == 1:
            self._scale_and_rotate(a, qa, g)
        else:
            self._orient_and_scale(a, qa, g)
        entry = _Entry(qa, g, b)
        a.atts.append(entry)
        a.moves.append(entry)

    @staticmethod
    def _scale_and_rotate(a: _Cuboid, qa: np.ndarray, c: np.ndarray) -> None:
        """Second attach of a free cuboid: change one dim (or all) to fit, then rotate about the first point."""
        q0, g0 = a.atts[0].point, a.atts[0].world
        b = a.world(qa)
        if np.linalg.norm(b - c) < SCALE_EPS:
            return
        target = np.linalg.norm(c - g0)
        e = b - g0
        best, best_dim = 1e8, None
        for dim in SCALE_ORDER:
            n, m = a.change_vector(qa, dim), a.change_vector(q0, dim)
            if np.abs(n).sum() + np.abs(m).sum() < SCALE_EPS:
                continue
            s, disc = _grow_root(e, n - m, target)
            if disc > 0 and abs(s) < abs(best):
                best, best_dim = s, dim
        dims = a.dims.copy()
        if best_dim is not None:
            dims[best_dim] += best
        else:
            n = sum(a.change_vector(qa, d) for d in range(3))
            m = sum(a.change_vector(q0, d) for d in range(3))
            s, disc = _grow_root(e, n - m, target)
            if disc > 0 and not np.isnan(s):
                dims += s
        a.dims = dims
        a.center = a.center + (g0 - a.world(q0))
        u, v = a.world(qa) - g0, c - g0
        if np.linalg.norm(u) == 0 or np.linalg.norm(v) == 0 or np.linalg.norm(u - v) < SCALE_EPS:
            return
        a.rot = min_rotation(u, v) @ a.rot
        a.center = a.center + (g0 - a.world(q0))

    @staticmethod
    def _orient_and_scale(a: _Cuboid, qa: np.ndarray, c: np.ndarray) -> None:
        """Third and later attaches of a free cuboid (never reached by the published corpus)."""
        q0, g0, g1 = a.atts[0].point, a.atts[0].world, a.atts[1].world
        line = g1 - g0
        collinear = all(np.linalg.norm(np.cross(e.world - g0, line)) <= ORIENT_EPS for e in a.atts[2:])
        if collinear:
            b = a.world(qa)
            n = (g0 - g1) / (np.linalg.norm(g0 - g1) + 1e-8)

            def project(x):
                return x + ((n @ b - n @ x) / (n @ n + 1e-8)) * n

            a0 = project(g0)
            phi, omega = b - a0, project(c) - a0
            alpha, beta, gamma = phi @ phi, 2 * (phi @ phi), phi @ phi - omega @ omega
            with np.errstate(invalid="ignore"):
                s = (-beta + np.sqrt(beta ** 2 - 4 * alpha * gamma)) / (2 * alpha + 1e-8)
            if np.isnan(s):
                return
            mu = (1 + s) * phi
            if np.linalg.norm(mu) == 0 or np.linalg.norm(omega) == 0 or np.linalg.norm(mu - omega) < ORIENT_EPS:
                return
            mu_hat = mu / (np.linalg.norm(mu) + 1e-8)
            omega_hat = omega / (np.linalg.norm(omega) + 1e-8)
            theta = np.arccos(mu_hat @ omega_hat)
            turn = rodrigues(theta, n)
            if np.linalg.norm(turn @ mu_hat - omega_hat) > ORIENT_EPS:
                turn = rodrigues(theta, -n)
            a.rot = turn @ a.rot
            a.center = a.center + (g0 - a.world(q0))
        b = a.world(qa)
        tau = c - b
        if np.linalg.norm(tau) < ORIENT_EPS:
            return
        tau_hat = tau / (np.linalg.norm(tau) + 1e-8)
        chosen = None
        for dim in SCALE_ORDER:
            base = a.change_vector(q0, dim)
            if any(np.linalg.norm(a.change_vector(e.point, dim) - base) > ORIENT_EPS for e in a.atts):
                continue
            nu = a.change_vector(qa, dim)
            if tau_hat @ (nu / (np.linalg.norm(nu) + 1e-8)) > COS_THRESHOLD:
                chosen = dim  # the last qualifying dim wins
        if chosen is None:
            return
        nu = a.change_vector(qa, chosen)
        rate = 1 / (np.linalg.norm(nu - a.change_vector(q0, chosen)) + 1e-8)
        nu_hat = nu / (np.linalg.norm(nu) + 1e-8)
        lam = (nu_hat @ b - nu_hat @ c) / (nu_hat @ nu_hat + 1e-8)
        dims = a.dims.copy()
        dims[chosen] += np.linalg.norm(lam * nu_hat) * rate
        a.dims = dims
        a.center = a.center + (g0 - a.world(q0))

    @staticmethod
    def _close_gap(a: _Cuboid, b: _Cuboid) -> None:
        """Aligned cuboid, later attach: grow ``a`` toward ``b`` when they are apart by 5% or more."""
        if _inside(a.corners(), b) or _inside(b.corners(), a):
            return
        sa, sb = a.samples(), b.samples()
        threshold = GAP_FRACTION * max(a.dims.max(), b.dims.max())
        fast = (sa ** 2).sum(1)[:, None] + (sb ** 2).sum(1)[None] - 2 * sa @ sb.T  # (1000, 1000), by BLAS
        if np.sqrt(max(fast.min(), 0.0)) < threshold - 1e-9:  # clearly a small gap: the usual case
            return
        dist = ((sa[:, None, :] - sb[None, :, :]) ** 2).sum(-1)  # exact, for the original's tie-breaking
        nearest = dist.argmin(axis=1)
        i = int(dist[np.arange(len(sa)), nearest].argmin())
        p, c = sa[i], sb[nearest[i]]
        if np.linalg.norm(p - c) < threshold:
            return
        rho = np.clip(a.local(p), 0, 1)
        anchor = 1 - rho
        anchor_world = a.world(anchor)
        dims = a.dims.copy()
        for j in range(3):
            kappa = (rho[j] - 0.5) * a.rot[j, j]
            delta = (c[j] - p[j]) / (2 * kappa) if kappa != 0 else 0.0
            if delta > 0:
                dims[j] += delta
        a.dims = dims
        a.center = a.center + (anchor_world - a.world(anchor))

    # -- commands built from attach ---------------------------------------------------------------

    def squeeze(self, s: Squeeze) -> None:
        """Two attaches: ``face`` against ``first``, the opposite face against ``second``."""
        mover, first, second = self.get(s.mover), self.get(s.first), self.get(s.second)
        for face, target in ((s.face, first), (OPPOSITE[s.face], second)):
            axis, value = FACE_POINTS[face]
            qa = np.full(3, 0.5)
            qa[axis] = value
            qb = np.empty(3)
            qb[axis] = value if target is self.bbox else 1 - value
            qb[[d for d in range(3) if d != axis]] = s.uv
            self.attach(mover, target, qa, qb)

    def reflect(self, source: _Cuboid, axis: int) -> None:
        """A copy replaying ``source``'s moves mirrored about the block's plane normal to ``axis``."""
        copy = self._copy(source, "reflect", axis)
        for entry in list(source.moves):
            qa = entry.point.copy()
            qa[axis] = 1 - qa[axis]
            g = source.world(entry.point)
            g[axis] = -g[axis]  # the mirror plane passes through the bbox centre, the local origin
            self.attach(copy, entry.other, qa, np.clip(entry.other.local(g), 0, 1))

    def translate(self, t: Translate) -> None:
        """``count`` copies replaying ``source``'s moves shifted by multiples of the step."""
        source = self.get(t.source)
        axis = AXES.index(t.axis)
        step = self.bbox.dims[axis] * t.fraction / t.count
        for i in range(1, t.count + 1):
            copy = self._copy(source, "translate", None)
            for entry in list(source.moves):
                g = source.world(entry.point)
                g[axis] += i * step
                self.attach(copy, entry.other, entry.point.copy(), np.clip(entry.other.local(g), 0, 1))

    def _copy(self, source: _Cuboid, made_by: str, axis: int | None) -> _Cuboid:
        if source is self.bbox:
            raise self.fail(f"bbox cannot be copied by {made_by}")
        name = f"cube{len(self.cuboids) - 1}"
        if name in self.cuboids:
            raise self.fail(f"{made_by} makes {name}, a name already declared")
        copy = _Cuboid(name, source.dims.copy(), source.aligned, parent=source, parent_axis=axis, made_by=made_by)
        self.cuboids[name] = copy
        return copy


def _grow_root(e: np.ndarray, delta: np.ndarray, target: float) -> tuple[float, float]:
    """The "+" root s of |e + s delta| = target and its discriminant (s is NaN when that is negative)."""
    alpha, beta, gamma = delta @ delta, 2 * (e @ delta), e @ e - target ** 2
    disc = beta ** 2 - 4 * alpha * gamma
    with np.errstate(invalid="ignore"):
        s = (-beta + np.sqrt(disc)) / (2 * alpha + 1e-8)
    return float(s), float(disc)


def _inside(points: np.ndarray, cuboid: _Cuboid) -> bool:
    """Whether any of ``points`` (N, 3) lies in ``cuboid`` (boundary included)."""
    q = cuboid.local(points)
    return bool(((q >= 0) & (q <= 1)).all(axis=1).any())


def rodrigues(theta: float, axis: np.ndarray) -> np.ndarray:
    """(3, 3) rotation by ``theta`` about the unit vector ``axis`` (right-hand rule)."""
    x, y, z = axis
    cross = np.array([[0, -z, y], [z, 0, -x], [-y, x, 0]])
    return np.cos(theta) * np.eye(3) + np.sin(theta) * cross + (1 - np.cos(theta)) * np.outer(axis, axis)


def min_rotation(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(3, 3) rotation turning direction ``u`` onto ``v`` about their common normal.

    Exactly parallel or opposite vectors take the original's fallback: a half turn about an axis
    built from ``u`` (not always perpendicular to it).
    """
    u_hat, v_hat = u / np.linalg.norm(u), v / np.linalg.norm(v)
    k = np.cross(u_hat, v_hat)
    norm = np.linalg.norm(k)
    if norm != 0:
        with np.errstate(invalid="ignore"):
            theta = np.arccos(u_hat @ v_hat)
        if theta == 0 or np.isnan(theta):
            return np.eye(3)
        return rodrigues(theta, k / norm)
    w = u_hat
    if w[0] ** 2 != 0:
        axis = np.array([w[0], -w[2], w[1]])
    elif w[1] ** 2 != 0:
        axis = np.array([w[2], w[1], -w[0]])
    else:
        axis = np.array([-w[1], w[0], w[2]])
    return rodrigues(np.pi, axis / np.linalg.norm(axis))
