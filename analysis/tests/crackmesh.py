"""Hand-built result files for the crack-graph tests: a structured mesh of squares of side
``d``, each cut into two triangles along its "/" diagonal, with axis-aligned slots cut
out of whole cells, and break events chosen by hand. The file has what ``result.nc`` has
for the crack graph (docs/result-format.md): the split mesh, the joints, the series and
the event catalogue."""

from __future__ import annotations

import json
from collections.abc import Sequence

import numpy as np
import xarray as xr


class Grid:
    """A ``nx x ny`` grid of cells of side ``d`` with lower-left corner ``(x0, y0)``;
    ``slots`` are cell boxes ``(i0, j0, i1, j1)`` (cells i0..i1-1, j0..j1-1) cut out."""

    def __init__(self, nx: int, ny: int, d: float = 1e-3,
                 slots: Sequence[tuple[int, int, int, int]] = ()) -> None:
        self.nx, self.ny, self.d = nx, ny, d
        self.x0, self.y0 = -0.5 * nx * d, -0.5 * ny * d
        self.slots = list(slots)
        faces = []
        for j in range(ny):
            for i in range(nx):
                if any(a <= i < c and b <= j < e for a, b, c, e in self.slots):
                    continue
                p00, p10, p11, p01 = (i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)
                faces.append((p00, p10, p11))  # anticlockwise
                faces.append((p00, p11, p01))
        self.faces = faces
        # joints: edges shared by two faces
        owner: dict[tuple, tuple[int, int]] = {}
        joints = []
        for t, f in enumerate(faces):
            for k in range(3):
                a, b = f[k], f[(k + 1) % 3]
                key = (min(a, b), max(a, b))
                if key in owner:
                    ta, ka = owner.pop(key)
                    joints.append((ta, ka, t, k, key))
                else:
                    owner[key] = (t, k)
        self.joints = joints
        self.joint_index = {key: n for n, (*_, key) in enumerate(joints)}

    def xy(self, p: tuple[int, int]) -> tuple[float, float]:
        return self.x0 + p[0] * self.d, self.y0 + p[1] * self.d

    def joint(self, p: tuple[int, int], q: tuple[int, int]) -> int:
        """The joint along the edge between grid points ``p`` and ``q``."""
        key = (min(p, q), max(p, q))
        if key not in self.joint_index:
            raise KeyError(f"no joint between {p} and {q}")
        return self.joint_index[key]

    def chain(self, points: Sequence[tuple[int, int]]) -> list[int]:
        """The joints along a polyline of grid points."""
        return [self.joint(a, b) for a, b in zip(points[:-1], points[1:])]

    def flaw(self, box: tuple[int, int, int, int]) -> dict:
        """The case's flaw of a horizontal slot box."""
        i0, j0, i1, j1 = box
        (xa, ya), (xb, yb) = self.xy((i0, j0)), self.xy((i1, j1))
        return {"centre": [0.5 * (xa + xb), 0.5 * (ya + yb)], "length": xb - xa,
                "angle_deg": 0.0, "aperture": yb - ya}

    def dataset(self, breaks: Sequence[tuple[int, float, float]], t_end: float = 1.0,
                peak_time: float = 0.5, peak_stress: float = 100e6,
                flaws: Sequence[dict] | None = None) -> xr.Dataset:
        """The result file of breaks ``(joint, time, damage type)``; the axial stress
        rises linearly to ``peak_stress`` at ``peak_time`` and falls to half at
        ``t_end``."""
        nf = len(self.faces)
        node = np.array([self.xy(p) for f in self.faces for p in f])
        face_nodes = np.arange(3 * nf).reshape(nf, 3)
        jn = np.array([[3 * ta + ka, 3 * ta + (ka + 1) % 3] for ta, ka, *_ in self.joints])
        # on face B the edge runs the other way: b0 at a0's place
        jnb = np.array([[3 * tb + (kb + 1) % 3, 3 * tb + kb] for _, _, tb, kb, _ in self.joints])
        mid = 0.5 * (node[jn[:, 0]] + node[jn[:, 1]])
        length = np.hypot(*(node[jn[:, 1]] - node[jn[:, 0]]).T)
        tri = node[face_nodes]
        e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
        area = 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
        st = np.linspace(0.0, t_end, 201)
        stress = np.where(st <= peak_time, peak_stress * st / peak_time,
                          peak_stress * (1 - 0.5 * (st - peak_time) / (t_end - peak_time)))
        ev = sorted(breaks, key=lambda b: b[1])
        ev_j = np.array([b[0] for b in ev], dtype=np.int32)
        ev_t = np.array([b[1] for b in ev], dtype=float)
        ev_ty = np.array([b[2] for b in ev], dtype=float)
        ev_cls = np.where(ev_ty >= 0.75, 0, np.where(ev_ty <= 0.25, 1, 2)).astype(np.int8)
        if flaws is None:
            flaws = [self.flaw(s) for s in self.slots]
        case = {"title": "hand-built", "geometry": {
            "shape": "rectangle", "width": self.nx * self.d, "height": self.ny * self.d,
            "flaws": list(flaws)}, "mesh": {"element_size": self.d}}
        ds = xr.Dataset(
            {
                "mesh": ((), np.int32(0), {"cf_role": "mesh_topology",
                                            "topology_dimension": 2}),
                "node_x": (("n_node",), node[:, 0]),
                "node_y": (("n_node",), node[:, 1]),
                "face_nodes": (("n_face", "n_face_nodes"), face_nodes.astype(np.int32)),
                "face_area": (("n_face",), area),
                "joint_nodes": (("n_joint", "two"), jn.astype(np.int32)),
                "joint_nodes_b": (("n_joint", "two"), jnb.astype(np.int32)),
                "joint_faces": (("n_joint", "two"),
                                np.array([[ta, tb] for ta, _, tb, *_ in self.joints],
                                         dtype=np.int32)),
                "joint_x": (("n_joint",), mid[:, 0]),
                "joint_y": (("n_joint",), mid[:, 1]),
                "joint_length": (("n_joint",), length),
                "series_time": (("series_time",), st),
                "axial_stress": (("series_time",), stress),
                "event_time": (("event",), ev_t),
                "event_joint": (("event",), ev_j),
                "event_damage_type": (("event",), ev_ty),
                "event_class": (("event",), ev_cls),
            },
            attrs={"case_json": json.dumps(case), "shape": "rectangle",
                   "element_size_m": self.d, "damage_type_tensile_min": 0.75,
                   "damage_type_shear_max": 0.25, "flaw_count": len(flaws)},
        )
        return ds
