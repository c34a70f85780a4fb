"""The crack graph of a run, read from ``result.nc`` alone: which flaw features the cracks
start from, which ones they link and when, and the crack network's topology.

* **Vertices** are the specimen's mesh vertices: the split mesh's coincident nodes
  (``3 t + k``) merged by their reference coordinates.
* **Edges** are the fully broken joints, each with its break time, damage type and class
  (the break-event catalogue ``event_*``, or without it the last frame's
  ``joint_break_time`` and ``joint_damage_type``) and its reference length.
* **Features** are sets of vertices on the specimen's free surfaces: each flaw's faces
  (``flaw0``), its two tips (the face vertices within ``r0`` of the end of its centre
  line: ``flaw0.left`` and ``flaw0.right``, or ``lower`` and ``upper`` for a vertical flaw)
  and its centre region (the middle third of its faces, ``flaw0.centre``); the outer
  boundary (``boundary``) and its sides (``top`` and ``bottom``, where the platens bear,
  with the corners, and ``left`` and ``right``; on a disc, the flats or poles and the two
  arcs between them); each hole's faces (``hole0``), apart from the outer boundary.
* A union-find over the breaks in time order gives, for any two features, the first
  break after which a path of broken joints joins a vertex of one to a vertex of the
  other (:func:`first_links`). Flaws or the outer boundary can be made *transparent*:
  their vertices then count as joined from the start (a path may run through them).

``r0 = R0_FACTOR h`` (2.5 element sizes) is the radius of a tip and the distance from a
feature within which a break counts for its initiation. Every length is in metres and in
the reference configuration.
"""

from __future__ import annotations

import heapq
import json
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np
import xarray as xr

from ..core.io import (DAMAGE_CLASSES, MissingFieldError, attr_float, damage_class,
                       damage_thresholds)
from ..core.io import flaws as case_flaws
from ..core.io import has
from ..core.io import holes as case_holes
from ..core.summary import find_peak

#: r0 = R0_FACTOR x h: the radius of a flaw tip, and how close to a feature a break must be
#: to count for its initiation (the issue's "2-3 h").
R0_FACTOR = 2.5
#: The initiation angle is that of the crack's first R1_FACTOR x h from the feature.
R1_FACTOR = 5.0
#: A path (or crack) is "tensile" (or "shear") when at least this share of its length is
#: in joints of that class; otherwise "mixed".
MODE_MAJORITY = 2.0 / 3.0


class CrackGraphError(ValueError):
    """The file cannot give a crack graph (see the message)."""


class NoBreaksError(CrackGraphError):
    """No joint broke in the run (or before the file ends)."""


# --- geometry -----------------------------------------------------------------------------


@dataclass
class FlawGeometry:
    """A pre-existing flaw: centre line from ``a`` to ``b`` (``b - a`` along +angle, or a
    path's first to last point), an open slot ``length x aperture`` (aperture > 0) or a
    closed crack (aperture 0). A flaw given as a path keeps its ``points``; its ``centre``
    is the point half-way along and its ``length`` the path's."""

    index: int
    centre: np.ndarray
    length: float
    angle_deg: float
    aperture: float
    points: np.ndarray | None = None

    @property
    def direction(self) -> np.ndarray:
        a = math.radians(self.angle_deg)
        return np.array([math.cos(a), math.sin(a)])

    @property
    def normal(self) -> np.ndarray:
        d = self.direction
        return np.array([-d[1], d[0]])

    def tip(self, end: str) -> np.ndarray:
        """The end ``"a"`` (centre - L/2 along the flaw) or ``"b"`` of the centre line."""
        if self.points is not None:
            return np.asarray(self.points[0 if end == "a" else -1], dtype=float)
        sign = -1.0 if end == "a" else 1.0
        return self.centre + sign * 0.5 * self.length * self.direction

    def outward(self, end: str) -> np.ndarray:
        """The flaw's direction pointing out of the flaw at tip ``end``."""
        if self.points is not None:
            p = np.asarray(self.points, dtype=float)
            d = p[0] - p[1] if end == "a" else p[-1] - p[-2]
            return d / np.hypot(*d)
        return -self.direction if end == "a" else self.direction

    def tip_names(self) -> tuple[str, str]:
        """Names of tips a and b: left / right, or lower / upper for a vertical flaw."""
        a, b = self.tip("a"), self.tip("b")
        if abs(a[0] - b[0]) > 1e-9 * max(self.length, 1e-12):
            return ("left", "right") if a[0] < b[0] else ("right", "left")
        return ("lower", "upper") if a[1] < b[1] else ("upper", "lower")

    def local(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Coordinates of points ``p`` (..., 2): ``s`` along the flaw from its centre and
        ``t`` along its normal (for a path: the distance along it from the point half-way
        along, to the nearest point of it, and the distance from it, signed to the left)."""
        if self.points is None:
            d = np.asarray(p, dtype=float) - self.centre
            return d @ self.direction, d @ self.normal
        q = np.asarray(p, dtype=float).reshape(-1, 2)
        pts = np.asarray(self.points, dtype=float)
        seg = np.diff(pts, axis=0)
        seg_len = np.hypot(*seg.T)
        start = np.concatenate([[0.0], np.cumsum(seg_len)[:-1]])
        best = np.full(len(q), np.inf)
        s_out = np.zeros(len(q))
        t_out = np.zeros(len(q))
        for i in range(len(seg)):
            u = seg[i] / seg_len[i]
            d = q - pts[i]
            along = np.clip(d @ u, 0.0, seg_len[i])
            foot = pts[i] + along[:, None] * u
            dist = np.hypot(*(q - foot).T)
            side = np.sign(d[:, 0] * u[1] - d[:, 1] * u[0]) * -1.0
            closer = dist < best
            best = np.where(closer, dist, best)
            s_out = np.where(closer, start[i] + along - 0.5 * self.length, s_out)
            t_out = np.where(closer, side * dist, t_out)
        shape = np.shape(p)[:-1]
        return s_out.reshape(shape), t_out.reshape(shape)

    def outline(self) -> np.ndarray:
        """The slot's corners (anticlockwise), or the crack's points."""
        if self.points is not None and self.aperture <= 0:
            return np.asarray(self.points, dtype=float)
        if self.points is not None:
            pts = np.asarray(self.points, dtype=float)
            left = [pts[i] + 0.5 * self.aperture * self._normal_at(i) for i in range(len(pts))]
            right = [pts[i] - 0.5 * self.aperture * self._normal_at(i) for i in range(len(pts))]
            return np.array(right + left[::-1])
        a, b = self.tip("a"), self.tip("b")
        if self.aperture <= 0:
            return np.array([a, b])
        o = 0.5 * self.aperture * self.normal
        return np.array([a - o, b - o, b + o, a + o])

    def face_point(self, p: np.ndarray) -> np.ndarray:
        """The point of the flaw's face nearest to ``p`` (its centre line's nearest point,
        moved half the aperture to ``p``'s side)."""
        s, t = self.local(p)
        side = 1.0 if float(t) >= 0 else -1.0
        if self.points is None:
            off = side * 0.5 * self.aperture * self.normal
            return self.centre + float(s) * self.direction + off
        pts = np.asarray(self.points, dtype=float)
        q = np.asarray(p, dtype=float).reshape(2)
        best, foot = np.inf, pts[0]
        for a, b in zip(pts[:-1], pts[1:]):
            u = b - a
            x = a + np.clip(float((q - a) @ u) / float(u @ u), 0.0, 1.0) * u
            if np.hypot(*(q - x)) < best:
                best, foot = float(np.hypot(*(q - x))), x
        away = q - foot
        n = np.hypot(*away)
        return foot + (0.5 * self.aperture * away / n if n > 0 else 0.0)

    def _normal_at(self, i: int) -> np.ndarray:
        """The mitred offset direction of a path at its point ``i`` (the mesher's)."""
        pts = np.asarray(self.points, dtype=float)

        def left(a: np.ndarray, b: np.ndarray) -> np.ndarray:
            d = (b - a) / np.hypot(*(b - a))
            return np.array([-d[1], d[0]])

        if i == 0:
            return left(pts[0], pts[1])
        if i == len(pts) - 1:
            return left(pts[-2], pts[-1])
        n0, n1 = left(pts[i - 1], pts[i]), left(pts[i], pts[i + 1])
        m = n0 + n1
        m_unit = m / np.hypot(*m)
        return m_unit / float(m_unit @ n0)

    def outline_distance(self, p: np.ndarray) -> np.ndarray:
        """Distance of points ``p`` (n, 2) from the flaw's outline (its faces)."""
        if self.points is not None:
            # a path: the distance from the faces' polyline (the slot's outline, closed)
            return _polyline_distance(np.asarray(p, dtype=float).reshape(-1, 2),
                                      self.outline(), closed=self.aperture > 0)
        s, t = self.local(p)
        half_l, half_a = 0.5 * self.length, 0.5 * self.aperture
        ds = np.maximum(np.abs(s) - half_l, 0.0)
        dt = np.maximum(np.abs(t) - half_a, 0.0)
        outside = np.hypot(ds, dt)
        # inside the slot (only on its faces in a mesh): the distance to the nearest side
        inside = np.minimum(half_l - np.abs(s), half_a - np.abs(t))
        return np.where((ds > 0) | (dt > 0), outside, np.maximum(inside, 0.0))


def _polyline_distance(q: np.ndarray, pts: np.ndarray, closed: bool) -> np.ndarray:
    """Distance of points ``q`` (n, 2) from the polyline ``pts`` (closed or open)."""
    if closed:
        pts = np.vstack([pts, pts[:1]])
    d = np.full(len(q), np.inf)
    for a, b in zip(pts[:-1], pts[1:]):
        u = b - a
        t = np.clip(((q - a) @ u) / float(u @ u), 0.0, 1.0)
        d = np.minimum(d, np.hypot(*(q - (a + t[:, None] * u)).T))
    return d


@dataclass
class Feature:
    """A named set of vertices on a free surface (see the module's docstring)."""

    key: str
    label: str
    kind: str  # "tip", "centre", "flaw", "hole", "boundary", "side"
    vertices: np.ndarray
    flaw: int | None = None
    end: str | None = None  # "a" or "b" for a tip


@dataclass
class CrackGraph:
    """The crack graph of one run (:func:`crack_graph`)."""

    h: float
    xy: np.ndarray  # (n_vertex, 2) reference coordinates [m]
    vertex_node: np.ndarray  # (n_vertex,) a node of the split mesh at each vertex
    face_vertices: np.ndarray  # (n_face, 3) vertex ids of the triangles
    face_area: np.ndarray  # (n_face,) reference areas [m2]
    joint_faces: np.ndarray  # (n_joint, 2) the triangles A and B of each joint
    joint_vertices: np.ndarray  # (n_joint, 2) vertex ids
    joint_length: np.ndarray
    joint_mid: np.ndarray  # (n_joint, 2)
    # the breaks in time order
    break_joint: np.ndarray
    break_time: np.ndarray
    break_type: np.ndarray
    break_class: np.ndarray  # 0 tensile, 1 shear, 2 mixed
    on_boundary: np.ndarray  # (n_vertex,) bool: a free surface (outer, slot or closed flaw)
    flaws: list[FlawGeometry]
    features: list[Feature]
    series_time: np.ndarray
    series_stress: np.ndarray
    peak_time: float
    peak_stress: float
    end_time: float
    area: float  # the specimen's area (flaws cut out) [m2]
    # for each joint, its index in the breaks in time order (-1 if intact)
    break_index: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self.break_index = np.full(len(self.joint_length), -1, dtype=np.int64)
        self.break_index[self.break_joint] = np.arange(len(self.break_joint))

    @property
    def r0(self) -> float:
        return R0_FACTOR * self.h

    @property
    def r1(self) -> float:
        return R1_FACTOR * self.h

    def feature(self, key: str) -> Feature:
        for f in self.features:
            if f.key == key:
                return f
        raise KeyError(f"no feature {key!r} (features: {', '.join(self.feature_keys())})")

    def feature_keys(self) -> list[str]:
        return [f.key for f in self.features]

    def stress_at(self, t: float) -> float:
        """The axial stress at time ``t`` [Pa], interpolated between series samples."""
        if not len(self.series_time) or not math.isfinite(t):
            return math.nan
        return float(np.interp(t, self.series_time, self.series_stress))

    def share_of_peak(self, stress: float) -> float:
        return stress / self.peak_stress if self.peak_stress > 0 else math.nan

    def breaks_until(self, t: float) -> int:
        """The number of breaks at or before ``t``."""
        return int(np.searchsorted(self.break_time, t, side="right"))


def _quantized(x: np.ndarray, y: np.ndarray, q: float) -> np.ndarray:
    return np.stack([np.round(x / q), np.round(y / q)], axis=1).astype(np.int64)


def _case(ds: xr.Dataset) -> dict:
    try:
        return json.loads(ds.attrs.get("case_json", "{}"))
    except ValueError:
        return {}


def _breaks(ds: xr.Dataset, n_joint: int, thresholds: tuple[float, float]
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(joint, time, damage type, class) of every break, in time order."""
    if has(ds, "event_joint", "event_time", "event_damage_type"):
        joint = np.asarray(ds["event_joint"].values, dtype=np.int64)
        time = np.asarray(ds["event_time"].values, dtype=float)
        dtype = np.asarray(ds["event_damage_type"].values, dtype=float)
        if has(ds, "event_class"):
            cls = np.asarray(ds["event_class"].values, dtype=np.int8)
        else:
            cls = damage_class(dtype, *thresholds)
        ok = (joint >= 0) & (joint < n_joint) & np.isfinite(time)
        joint, time, dtype, cls = joint[ok], time[ok], dtype[ok], cls[ok]
        # a joint breaks once; keep its first event
        _, first = np.unique(joint, return_index=True)
        keep = np.sort(first)
        joint, time, dtype, cls = joint[keep], time[keep], dtype[keep], cls[keep]
    elif has(ds, "joint_break_time", "joint_damage_type") and int(ds.sizes.get("time", 0)):
        bt = np.asarray(ds["joint_break_time"].isel(time=-1).values, dtype=float)
        ty = np.asarray(ds["joint_damage_type"].isel(time=-1).values, dtype=float)
        joint = np.nonzero(np.isfinite(bt))[0].astype(np.int64)
        time, dtype = bt[joint], ty[joint]
        cls = damage_class(dtype, *thresholds)
    else:
        raise MissingFieldError(["event_joint, event_time, event_damage_type (or the fields "
                                 "joint_break_time and joint_damage_type)"], "the crack graph")
    order = np.argsort(time, kind="stable")
    return joint[order], time[order], dtype[order], cls[order].astype(np.int8)


def crack_graph(ds: xr.Dataset) -> CrackGraph:
    """The crack graph of the run in ``ds`` (an fdem result file).

    Raises :class:`NoBreaksError` if no joint broke,
    :class:`~fdem_analysis.core.io.MissingFieldError` if the file lacks the joints or the
    breaks, and :class:`CrackGraphError` for a mesh it cannot read.
    """
    for name in ("joint_nodes", "joint_length", "face_nodes"):
        if not has(ds, name):
            raise MissingFieldError([name], "the crack graph")
    x = np.asarray(ds["node_x"].values, dtype=float)
    y = np.asarray(ds["node_y"].values, dtype=float)
    jl = np.asarray(ds["joint_length"].values, dtype=float)
    h = attr_float(ds, "element_size_m")
    if not (math.isfinite(h) and h > 0):
        h = float(np.median(jl)) if len(jl) else math.nan
    if not (math.isfinite(h) and h > 0):
        raise CrackGraphError("the mesh has no joints and no element size (element_size_m)")
    q = 1e-6 * h
    keys = _quantized(x, y, q)
    uniq, vertex_node, node_vertex = np.unique(keys, axis=0, return_index=True,
                                               return_inverse=True)
    node_vertex = node_vertex.reshape(-1)
    nv = len(uniq)
    xy = np.zeros((nv, 2))
    xy[node_vertex, 0] = x
    xy[node_vertex, 1] = y
    jn = np.asarray(ds["joint_nodes"].values, dtype=np.int64)
    jv = node_vertex[jn]
    if np.any(jv[:, 0] == jv[:, 1]):
        raise CrackGraphError("a joint joins a vertex to itself (coincident mesh vertices?)")
    if has(ds, "joint_x", "joint_y"):
        jmid = np.stack([np.asarray(ds["joint_x"].values, dtype=float),
                         np.asarray(ds["joint_y"].values, dtype=float)], axis=1)
    else:
        jmid = 0.5 * (xy[jv[:, 0]] + xy[jv[:, 1]])
    # free surfaces: triangle edges without a joint (once: outer boundary or slot faces;
    # twice: the two faces of a closed flaw)
    fv = node_vertex[np.asarray(ds["face_nodes"].values, dtype=np.int64)]
    edges = np.concatenate([fv[:, [0, 1]], fv[:, [1, 2]], fv[:, [2, 0]]])
    edges.sort(axis=1)
    ekey = edges[:, 0] * nv + edges[:, 1]
    jkey = np.sort(jv, axis=1)
    jkey = jkey[:, 0] * nv + jkey[:, 1]
    free = ~np.isin(ekey, jkey)
    on_boundary = np.zeros(nv, dtype=bool)
    on_boundary[edges[free].reshape(-1)] = True
    thresholds = damage_thresholds(ds)
    bj, bt, bty, bcls = _breaks(ds, len(jl), thresholds)
    if not len(bj):
        t_end = float(ds["series_time"].values[-1]) if ds.sizes.get("series_time", 0) else 0.0
        raise NoBreaksError(
            f"no joint broke in this run (the file ends at t = {t_end * 1e3:.4g} ms with no "
            "break event): there is no crack to measure (killed before the first break?)")
    flaw_geoms = [FlawGeometry(i, np.array([f["centre_x"], f["centre_y"]]), f["length"],
                               f["angle_deg"], f["aperture"],
                               np.asarray(f["points"], dtype=float) if f.get("path") else None)
                  for i, f in enumerate(case_flaws(ds))]
    case = _case(ds)
    shape = str(ds.attrs.get("shape", case.get("geometry", {}).get("shape", "rectangle")))
    features = _features(xy, on_boundary, flaw_geoms, h, shape, case_holes(ds))
    st = np.asarray(ds["series_time"].values, dtype=float)
    ss = np.asarray(ds["axial_stress"].values, dtype=float)
    ok = np.isfinite(st) & np.isfinite(ss)
    st, ss = st[ok], ss[ok]
    peak = find_peak(ds)
    if has(ds, "face_area"):
        face_area = np.asarray(ds["face_area"].values, dtype=float)
    else:
        t = xy[fv]
        e1, e2 = t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]
        face_area = 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    area = float(face_area.sum())
    if has(ds, "joint_faces"):
        jf = np.asarray(ds["joint_faces"].values, dtype=np.int64)
    else:  # node 3 t + k is vertex k of triangle t
        jf = np.stack([jn[:, 0] // 3, node_face_b(ds, jn)], axis=1)
    end_time = float(st[-1]) if len(st) else (float(bt[-1]) if len(bt) else 0.0)
    return CrackGraph(
        h=h, xy=xy, vertex_node=vertex_node, face_vertices=fv, face_area=face_area,
        joint_faces=jf, joint_vertices=jv, joint_length=jl, joint_mid=jmid,
        break_joint=bj, break_time=bt, break_type=bty, break_class=bcls,
        on_boundary=on_boundary, flaws=flaw_geoms, features=features,
        series_time=st, series_stress=ss,
        peak_time=peak.time if peak else math.nan,
        peak_stress=peak.stress if peak else math.nan,
        end_time=end_time, area=area)


def node_face_b(ds: xr.Dataset, jn: np.ndarray) -> np.ndarray:
    """Triangle B of each joint from ``joint_nodes_b`` (node ``3 t + k`` is on ``t``)."""
    if not has(ds, "joint_nodes_b"):
        raise MissingFieldError(["joint_faces (or joint_nodes_b)"], "the crack graph")
    return np.asarray(ds["joint_nodes_b"].values, dtype=np.int64)[:, 0] // 3


def _piece_roots(g: CrackGraph, upto: int) -> np.ndarray:
    """The piece (a root triangle) of every triangle after the first ``upto`` breaks:
    triangles held together by intact joints."""
    nf = len(g.face_area)
    intact = np.ones(len(g.joint_length), dtype=bool)
    intact[g.break_joint[:upto]] = False
    par = list(range(nf))

    def find(a: int) -> int:
        while par[a] != a:
            par[a] = par[par[a]]
            a = par[a]
        return a

    for a, b in g.joint_faces[intact].tolist():
        ra, rb = find(a), find(b)
        if ra != rb:
            par[rb] = ra
    return np.array([find(i) for i in range(nf)], dtype=np.int64)


def pieces(g: CrackGraph, upto: int) -> np.ndarray:
    """The areas [m2] of the pieces the specimen is in after the first ``upto`` breaks
    (triangles held together by intact joints), largest first."""
    roots = _piece_roots(g, upto)
    areas = np.bincount(roots, weights=g.face_area, minlength=len(g.face_area))
    return np.sort(areas[areas > 0])[::-1]


def cut_off(g: CrackGraph, k: int) -> float:
    """The area [m2] that break ``k`` (index in time order) cuts off: the smaller of the
    two pieces on either side of its joint just after it, 0 if they are still one."""
    roots = _piece_roots(g, k + 1)
    a, b = (int(roots[f]) for f in g.joint_faces[int(g.break_joint[k])])
    if a == b:
        return 0.0
    areas = np.bincount(roots, weights=g.face_area, minlength=len(g.face_area))
    return float(min(areas[a], areas[b]))


def _features(xy: np.ndarray, on_boundary: np.ndarray, flaws: list[FlawGeometry], h: float,
              shape: str, holes: Sequence[np.ndarray] = ()) -> list[Feature]:
    """The features (flaws, their tips and centres, the holes, the outer boundary and its
    sides)."""
    tol = 1e-3 * h
    r0 = R0_FACTOR * h
    bnd = np.nonzero(on_boundary)[0]
    pts = xy[bnd]
    taken = np.zeros(len(bnd), dtype=bool)
    out: list[Feature] = []
    for f in flaws:
        on = f.outline_distance(pts) <= tol
        taken |= on
        verts = bnd[on]
        p = xy[verts]
        s, t = f.local(p)
        names = f.tip_names()
        centre = np.abs(s) <= f.length / 6.0 + tol
        d_tip = {e: np.hypot(*(p - f.tip(e)).T) - 0.5 * f.aperture for e in ("a", "b")}
        out.append(Feature(f"flaw{f.index}", f"flaw {f.index}", "flaw", verts, f.index))
        for e, name in zip(("a", "b"), names):
            other = "b" if e == "a" else "a"
            tip = (d_tip[e] <= r0 + tol) & (d_tip[e] <= d_tip[other])
            # a coarse mesh (r0 > L/3): the vertex goes to the nearer of tip and centre
            tip &= ~centre | (d_tip[e] < np.abs(t) - 0.5 * f.aperture)
            out.append(Feature(f"flaw{f.index}.{name}", f"flaw {f.index} {name} tip", "tip",
                               verts[tip], f.index, e))
        out.append(Feature(f"flaw{f.index}.centre", f"flaw {f.index} centre", "centre",
                           verts[centre], f.index))
    for i, poly in enumerate(holes):
        # a hole's faces: the free vertices on its outline (a circle's polygon of the
        # mesher's sides lies within h^2 / (8 r) of the 256-gon drawn here)
        on = ~taken & (_polyline_distance(pts, np.asarray(poly, dtype=float), True) <= 0.5 * h)
        taken |= on
        out.append(Feature(f"hole{i}", f"hole {i}", "hole", bnd[on]))
    outer = bnd[~taken]
    out.append(Feature("boundary", "outer boundary", "boundary", outer))
    if len(outer):
        p = xy[outer]
        ymax, ymin = p[:, 1].max(), p[:, 1].min()
        xmax, xmin = p[:, 0].max(), p[:, 0].min()
        top = p[:, 1] >= ymax - tol
        bottom = p[:, 1] <= ymin + tol
        # the corners belong to the platens: no two sides share a vertex
        if shape == "rectangle":
            left = ~top & ~bottom & (p[:, 0] <= xmin + tol)
            right = ~top & ~bottom & (p[:, 0] >= xmax - tol)
        else:
            xc = 0.5 * (xmax + xmin)
            left = ~top & ~bottom & (p[:, 0] < xc)
            right = ~top & ~bottom & (p[:, 0] >= xc)
        for key, sel in (("top", top), ("bottom", bottom), ("left", left), ("right", right)):
            out.append(Feature(key, f"{key} side" if key in ("left", "right")
                               else f"{key} platen", "side", outer[sel]))
    return out


# --- union-find links ---------------------------------------------------------------------


class _UnionFind:
    def __init__(self, n: int, masks: list[int]) -> None:
        self.parent = list(range(n))
        self.mask = masks

    def find(self, a: int) -> int:
        p = self.parent
        root = a
        while p[root] != root:
            root = p[root]
        while p[a] != root:
            p[a], a = root, p[a]
        return root

    def union(self, a: int, b: int) -> tuple[int, int, int] | None:
        """Join the sets of ``a`` and ``b``; returns (root, mask_a, mask_b) or None."""
        ra, rb = self.find(a), self.find(b)
        if ra == rb:
            return None
        ma, mb = self.mask[ra], self.mask[rb]
        self.parent[rb] = ra
        self.mask[ra] = ma | mb
        return ra, ma, mb


def _bits(m: int) -> list[int]:
    out = []
    i = 0
    while m:
        if m & 1:
            out.append(i)
        m >>= 1
        i += 1
    return out


def first_links(g: CrackGraph, transparent: Iterable[str] = ()) -> dict[tuple[int, int], int]:
    """For each pair of features (indices ``i < j``) that a path of broken joints links,
    the index (into the breaks in time order) of the break that first linked them.

    The vertices of the ``transparent`` features (e.g. ``"flaw0"``, ``"boundary"``) are
    joined from the start, so that a path may run through them; pairs already joined then
    (sharing a vertex, or both touching a transparent feature) are left out.
    """
    nv = len(g.xy)
    masks = [0] * nv
    for fi, f in enumerate(g.features):
        bit = 1 << fi
        for v in f.vertices.tolist():
            masks[v] |= bit
    uf = _UnionFind(nv, masks)
    keys = g.feature_keys()
    for key in transparent:
        verts = g.features[keys.index(key)].vertices.tolist()
        for v in verts[1:]:
            uf.union(verts[0], v)
    setup: set[tuple[int, int]] = set()
    for v in range(nv):
        if uf.find(v) == v and uf.mask[v]:
            b = _bits(uf.mask[v])
            setup.update((i, j) for k, i in enumerate(b) for j in b[k + 1:])
    out: dict[tuple[int, int], int] = {}
    jv = g.joint_vertices
    for k, j in enumerate(g.break_joint.tolist()):
        r = uf.union(int(jv[j, 0]), int(jv[j, 1]))
        if r is None:
            continue
        _, ma, mb = r
        if not (ma and mb):
            continue
        for i in _bits(ma):
            for jj in _bits(mb):
                if i == jj:
                    continue
                pair = (i, jj) if i < jj else (jj, i)
                if pair not in out and pair not in setup:
                    out[pair] = k
    return out


@dataclass
class Path:
    """The shortest path of broken joints between two features."""

    joints: list[int]
    vertices: list[int]
    hubs: list[str]  # the transparent features it runs through
    length: float
    shares: dict[str, float]  # length share by class (tensile, shear, mixed)
    mean_damage_type: float

    @property
    def mode(self) -> str:
        return mode_of(self.shares)


def mode_of(shares: dict[str, float]) -> str:
    """``tensile`` / ``shear`` when at least :data:`MODE_MAJORITY` of the length is in that
    class, ``mixed`` otherwise (``n/a`` without length)."""
    if not shares or not all(math.isfinite(v) for v in shares.values()):
        return "n/a"
    if shares.get("tensile", 0.0) >= MODE_MAJORITY - 1e-12:
        return "tensile"
    if shares.get("shear", 0.0) >= MODE_MAJORITY - 1e-12:
        return "shear"
    return "mixed"


def class_shares(g: CrackGraph, joints: Sequence[int]) -> tuple[dict[str, float], float]:
    """Length shares of the classes among ``joints``, and their length-weighted mean
    damage type (0 shear .. 1 tensile)."""
    j = np.asarray(joints, dtype=np.int64)
    if not len(j):
        return {c: math.nan for c in DAMAGE_CLASSES}, math.nan
    pos = g.break_index[j]
    cls = g.break_class[pos]
    ty = g.break_type[pos]
    ln = g.joint_length[j]
    total = float(ln.sum())
    shares = {c: float(ln[cls == k].sum() / total) for k, c in enumerate(DAMAGE_CLASSES)}
    return shares, float((ln * ty).sum() / total)


def shortest_path(g: CrackGraph, upto: int, source: str, target: str,
                  transparent: Sequence[str] = ()) -> Path | None:
    """The shortest path (by reference length) of the joints broken by the first ``upto``
    breaks from a vertex of feature ``source`` to one of ``target``, running through the
    ``transparent`` features' vertices at no cost; ``None`` if there is none."""
    nv = len(g.xy)
    adj: dict[int, list[tuple[int, float, int]]] = {}
    jv = g.joint_vertices
    for j in g.break_joint[:upto].tolist():
        a, b = int(jv[j, 0]), int(jv[j, 1])
        w = float(g.joint_length[j])
        adj.setdefault(a, []).append((b, w, j))
        adj.setdefault(b, []).append((a, w, j))
    hubs = list(transparent)
    for k, key in enumerate(hubs):
        hub = nv + k
        for v in g.feature(key).vertices.tolist():
            adj.setdefault(v, []).append((hub, 0.0, -1 - k))
            adj.setdefault(hub, []).append((v, 0.0, -1 - k))
    targets = set(g.feature(target).vertices.tolist())
    dist: dict[int, float] = {}
    prev: dict[int, tuple[int, int]] = {}
    heap: list[tuple[float, int]] = []
    for v in g.feature(source).vertices.tolist():
        if v in adj:
            dist[v] = 0.0
            heap.append((0.0, v))
    heapq.heapify(heap)
    end = None
    while heap:
        d, v = heapq.heappop(heap)
        if d > dist.get(v, math.inf):
            continue
        if v in targets:
            end = v
            break
        for u, w, j in adj.get(v, ()):
            nd = d + w
            if nd < dist.get(u, math.inf):
                dist[u] = nd
                prev[u] = (v, j)
                heapq.heappush(heap, (nd, u))
    if end is None:
        return None
    joints: list[int] = []
    verts = [end]
    used: list[str] = []
    v = end
    while v in prev:
        p, j = prev[v]
        if j >= 0:
            joints.append(j)
        elif hubs[-1 - j] not in used:
            used.append(hubs[-1 - j])
        v = p
        if v < nv:
            verts.append(v)
    joints.reverse()
    verts.reverse()
    shares, mean_type = class_shares(g, joints)
    return Path(joints, verts, used, float(g.joint_length[joints].sum()) if joints else 0.0,
                shares, mean_type)


# --- the region between two flaws -----------------------------------------------------------


def convex_hull(points: np.ndarray) -> np.ndarray:
    """The convex hull of ``points`` (n, 2), anticlockwise (Andrew's monotone chain)."""
    pts = sorted(set(map(tuple, np.asarray(points, dtype=float).tolist())))
    if len(pts) <= 2:
        return np.asarray(pts, dtype=float)

    def cross(o: tuple, a: tuple, b: tuple) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list[tuple] = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    upper: list[tuple] = []
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.asarray(lower[:-1] + upper[:-1], dtype=float)


def within_hull(hull: np.ndarray, p: np.ndarray, margin: float) -> np.ndarray:
    """Whether each point of ``p`` (n, 2) is inside the convex polygon ``hull``
    (anticlockwise) or within ``margin`` of it."""
    p = np.atleast_2d(np.asarray(p, dtype=float))
    n = len(hull)
    inside = np.ones(len(p), dtype=bool)
    dmin = np.full(len(p), np.inf)
    for k in range(n):
        a, b = hull[k], hull[(k + 1) % n]
        e = b - a
        rel = p - a
        inside &= (e[0] * rel[:, 1] - e[1] * rel[:, 0]) >= 0
        ee = float(e @ e)
        s = np.clip((rel @ e) / ee, 0.0, 1.0) if ee > 0 else np.zeros(len(p))
        dmin = np.minimum(dmin, np.hypot(*(rel - s[:, None] * e).T))
    if n < 3:
        inside[:] = False
        if n == 1:
            dmin = np.hypot(*(p - hull[0]).T)
    return inside | (dmin <= margin)


def region_between(g: CrackGraph, flaws: Sequence[int]) -> np.ndarray:
    """The region between flaws: the convex hull of their outlines (a margin of ``r0``
    is added where it is used)."""
    return convex_hull(np.concatenate([g.flaws[i].outline() for i in flaws]))


# --- initiation ---------------------------------------------------------------------------


def feature_distances(g: CrackGraph, points: np.ndarray) -> dict[str, np.ndarray]:
    """Distance of ``points`` from each tip and centre region (inf where the point is not
    in the feature's zone): a tip's zone is the disc of ``r0`` (+ half the aperture)
    around the end of the centre line; the centre's, the points whose projection falls in
    the middle third of the flaw, measured from its face."""
    out: dict[str, np.ndarray] = {}
    for f in g.flaws:
        s, t = f.local(points)
        names = dict(zip(("a", "b"), f.tip_names()))
        for e in ("a", "b"):
            d = np.hypot(*(np.asarray(points) - f.tip(e)).T) - 0.5 * f.aperture
            out[f"flaw{f.index}.{names[e]}"] = np.maximum(d, 0.0)
        dc = np.where(np.abs(s) <= f.length / 6.0, np.maximum(np.abs(t) - 0.5 * f.aperture, 0.0),
                      np.inf)
        out[f"flaw{f.index}.centre"] = dc
    return out


def nearest_feature(g: CrackGraph, points: np.ndarray) -> tuple[list[str | None], np.ndarray]:
    """For each point, the tip or centre region within ``r0`` that is nearest (or None),
    and its distance."""
    d = feature_distances(g, points)
    if not d:
        return [None] * len(points), np.full(len(points), np.inf)
    keys = list(d)
    m = np.stack([d[k] for k in keys])
    best = np.argmin(m, axis=0)
    dist = m[best, np.arange(m.shape[1])]
    names: list[str | None] = [keys[b] if dd <= g.r0 else None for b, dd in zip(best, dist)]
    return names, dist


@dataclass
class Initiation:
    """The first crack at a flaw feature."""

    feature: str
    label: str
    time: float = math.nan
    stress: float = math.nan
    share_of_peak: float = math.nan
    before_peak: bool | None = None
    mode: str = "none"  # the class of the first break, "none" without one
    damage_type: float = math.nan
    joint: int = -1
    distance: float = math.nan
    # the crack's first r1: its direction
    angle_to_flaw_deg: float = math.nan
    angle_to_load_deg: float = math.nan
    crack_joints: int = 0
    crack_length: float = 0.0
    crack_mode: str = "n/a"
    crack_tensile_share: float = math.nan
    # the first shear break in the zone
    shear_time: float = math.nan
    shear_stress: float = math.nan


def _origin(g: CrackGraph, key: str, p: np.ndarray) -> tuple[np.ndarray, FlawGeometry, str]:
    feat = g.feature(key)
    f = g.flaws[feat.flaw]  # type: ignore[index]
    if feat.kind == "tip":
        return f.tip(feat.end or "a"), f, "tip"
    return f.face_point(p), f, "centre"


class UnionFind:
    """Disjoint sets of integers (the mesh's vertices joined by broken joints), made as
    they are met: :meth:`find` a set's root (with path halving), :meth:`join` two roots
    (the first stays the root)."""

    def __init__(self) -> None:
        self.parent: dict[int, int] = {}

    def find(self, a: int) -> int:
        parent = self.parent
        parent.setdefault(a, a)
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    def join(self, a: int, b: int) -> None:
        """Join the set of root ``b`` into that of root ``a``."""
        self.parent[b] = a


def crack_direction(g: CrackGraph, origin: np.ndarray, k0: int) -> tuple[np.ndarray, list[int]]:
    """The direction of the crack of break ``k0`` (index in time order) within ``r1`` of
    ``origin``: the breaks in that disc are joined in time order until the crack of
    ``k0`` reaches ``r1 - h`` from ``origin`` (or the breaks end); the direction is the
    principal axis of its joints' midpoints (weighted by length; a crack of one joint:
    that joint's direction), pointing away from ``origin``. Midpoints, not the joints'
    own directions: a crack along the mesh's edges zig-zags about its line. Returns (unit
    vector, the crack's joints)."""
    r1 = g.r1
    d_all = np.hypot(*(g.joint_mid[g.break_joint] - origin).T)
    inside = np.nonzero(d_all <= r1)[0]
    jv = g.joint_vertices
    uf = UnionFind()
    find = uf.find
    members: dict[int, list[int]] = {}
    reach: dict[int, float] = {}
    j0 = int(g.break_joint[k0])
    for k in inside.tolist():
        j = int(g.break_joint[k])
        a, b = find(int(jv[j, 0])), find(int(jv[j, 1]))
        ma = members.pop(a, [])
        r = max(reach.pop(a, 0.0), float(d_all[k]))
        if a != b:
            ma += members.pop(b, [])
            r = max(r, reach.pop(b, 0.0))
            uf.join(a, b)
        ma.append(j)
        members[a] = ma
        reach[a] = r
        if k >= k0 and reach.get(find(int(jv[j0, 0])), 0.0) >= r1 - g.h:
            break
    crack = members.get(find(int(jv[j0, 0])), [j0])
    mid = g.joint_mid[crack]
    w = g.joint_length[crack]
    if len(crack) == 1:
        e = g.xy[jv[j0, 1]] - g.xy[jv[j0, 0]]
        e = e / (np.linalg.norm(e) or 1.0)
    else:
        centroid = (mid * w[:, None]).sum(axis=0) / w.sum()
        d = mid - centroid
        vals, vecs = np.linalg.eigh((d * w[:, None]).T @ d)
        e = vecs[:, int(np.argmax(vals))]
    away = (mid * w[:, None]).sum(axis=0) / w.sum() - origin
    if float(e @ away) < 0:
        e = -e
    return e, crack


def _angle_deg(u: np.ndarray, v: np.ndarray) -> float:
    """The anticlockwise angle from ``u`` to ``v`` in (-180, 180]."""
    a = math.degrees(math.atan2(u[0] * v[1] - u[1] * v[0], u @ v))
    return 180.0 if a <= -180.0 else a


def _acute(u: np.ndarray, v: np.ndarray) -> float:
    """The acute angle between the lines along ``u`` and ``v`` [deg], 0..90."""
    c = abs(float(u @ v)) / (float(np.linalg.norm(u) * np.linalg.norm(v)) or 1.0)
    return math.degrees(math.acos(min(1.0, c)))


def initiations(g: CrackGraph) -> list[Initiation]:
    """The initiation at every tip and centre region of every flaw (:class:`Initiation`):
    the first break whose joint midpoint is within ``r0`` of the feature (the nearest
    feature where two are), its time, the axial stress then, its mode, and the direction
    of its crack's first ``r1`` (:func:`crack_direction`): against the flaw's plane (at
    a tip, the anticlockwise angle from the flaw's outward direction, -180..180; at the
    centre, the acute angle to the flaw, 0..90) and the acute angle to the loading axis
    (vertical; 0 = along the load)."""
    mids = g.joint_mid[g.break_joint]
    near, dist = nearest_feature(g, mids)
    out: list[Initiation] = []
    for feat in g.features:
        if feat.kind not in ("tip", "centre"):
            continue
        ini = Initiation(feat.key, feat.label)
        ks = [k for k, n in enumerate(near) if n == feat.key]
        if ks:
            k0 = ks[0]
            j0 = int(g.break_joint[k0])
            ini.time = float(g.break_time[k0])
            ini.stress = g.stress_at(ini.time)
            ini.share_of_peak = g.share_of_peak(ini.stress)
            if math.isfinite(g.peak_time):
                ini.before_peak = bool(ini.time <= g.peak_time)
            ini.mode = DAMAGE_CLASSES[int(g.break_class[k0])]
            ini.damage_type = float(g.break_type[k0])
            ini.joint = j0
            ini.distance = float(dist[k0])
            origin, f, kind = _origin(g, feat.key, g.joint_mid[j0])
            e, crack = crack_direction(g, origin, k0)
            if kind == "tip":
                ini.angle_to_flaw_deg = _angle_deg(f.outward(feat.end or "a"), e)
            else:
                ini.angle_to_flaw_deg = _acute(f.direction, e)
            ini.angle_to_load_deg = _acute(np.array([0.0, 1.0]), e)
            ini.crack_joints = len(crack)
            ini.crack_length = float(g.joint_length[crack].sum())
            shares, _ = class_shares(g, crack)
            ini.crack_mode = mode_of(shares)
            ini.crack_tensile_share = shares["tensile"]
            shear = [k for k in ks if int(g.break_class[k]) == 1]
            if shear:
                ini.shear_time = float(g.break_time[shear[0]])
                ini.shear_stress = g.stress_at(ini.shear_time)
        out.append(ini)
    return out


__all__ = [
    "CrackGraph", "CrackGraphError", "Feature", "FlawGeometry", "Initiation",
    "MODE_MAJORITY", "NoBreaksError", "Path", "R0_FACTOR", "R1_FACTOR", "UnionFind",
    "class_shares", "convex_hull", "crack_direction", "crack_graph", "first_links",
    "initiations", "mode_of", "nearest_feature", "cut_off", "pieces", "region_between",
    "shortest_path",
    "within_hull",
]
