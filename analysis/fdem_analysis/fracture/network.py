"""The crack network's topology, as fracture geologists measure it (Sanderson & Nixon
2015; as in FracPaQ and fractopo), from the crack graph (:mod:`.crackgraph`) at a time.

* **Nodes** are the vertices where the broken joints meet: **I** (one broken joint: a crack
  tip in the rock), **Y** (three), **X** (four or more: a vertex of the mesh may join more
  broken joints than four, and fractopo too counts such a "multijunction" as X), and
  **E** (a vertex on a free surface, the outer boundary or a flaw's face, with at least
  one broken joint: the crack ends on it). A vertex with two broken joints is a point of
  a branch, not a node.
* **Branches** are the chains of broken joints between two nodes; a closed loop of
  broken joints with no node on it is one branch with no ends. Branch classes by their
  two ends: I-I, C-I, C-C (C = Y or X) and, with an end on a free surface, I-E, C-E, E-E.
* From the counts: traces N_L = (I + Y) / 2, branches N_B = (I + 3 Y + 4 X) / 2 (E nodes
  do not count), connections per branch C_B = (3 Y + 4 X) / N_B and per trace
  C_L = 2 (Y + X) / N_L, P20 = N_L / A, B20 = N_B / A, P21 = the broken joints' length / A
  (A = the specimen's area, the flaws cut out), B22 = P21 x the mean branch length.
  Cracks run along the mesh's edges and zig-zag, so P21 is also given from the branches'
  end-to-end lengths.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..core.io import DAMAGE_CLASSES
from .crackgraph import CrackGraph, class_shares, mode_of

NODE_TYPES = ("I", "Y", "X", "E")
BRANCH_CLASSES = ("I - I", "C - I", "C - C", "I - E", "C - E", "E - E", "loop")


@dataclass
class Branch:
    """A chain of broken joints between two nodes."""

    vertices: list[int]
    joints: list[int]
    ends: tuple[str, str]  # node types of its two ends ("" for a loop)
    cluster: int = -1
    length: float = 0.0
    end_to_end: float = 0.0

    @property
    def branch_class(self) -> str:
        return branch_class(*self.ends)


def branch_class(a: str, b: str) -> str:
    """The class of a branch with end nodes of types ``a`` and ``b`` (I, Y, X, E)."""
    if not a or not b:
        return "loop"
    kinds = sorted("C" if t in ("Y", "X") else t for t in (a, b))
    order = {"C": 0, "I": 1, "E": 2}
    kinds.sort(key=lambda k: order[k])
    return f"{kinds[0]} - {kinds[1]}"


@dataclass
class Network:
    """The crack network at ``time``."""

    time: float
    breaks: int  # breaks counted (those at or before ``time``)
    node_vertices: dict[str, list[int]]
    branches: list[Branch]
    cluster_features: dict[int, list[str]]
    area: float
    length_by_class: dict[str, float]
    crack_length: float

    def parameters(self) -> dict[str, float]:
        """The counts and the Sanderson & Nixon parameters (see the module)."""
        n = {t: len(self.node_vertices.get(t, [])) for t in NODE_TYPES}
        n_i, n_y, n_x = n["I"], n["Y"], n["X"]
        n_l = (n_i + n_y) / 2.0
        n_b = (n_i + 3 * n_y + 4 * n_x) / 2.0
        a = self.area
        branches = self.branches
        mean_branch = (sum(b.length for b in branches) / len(branches)) if branches else 0.0
        out: dict[str, float] = {
            "time_s": self.time,
            "breaks": float(self.breaks),
            "nodes_I": float(n_i), "nodes_Y": float(n_y), "nodes_X": float(n_x),
            "nodes_E": float(n["E"]),
            "traces_N_L": n_l,
            "branches_N_B": n_b,
            "branches_counted": float(len(branches)),
            "clusters": float(len(self.cluster_features)),
            "connections_per_branch_C_B": (3 * n_y + 4 * n_x) / n_b if n_b > 0 else 0.0,
            "connections_per_trace_C_L": 2 * (n_y + n_x) / n_l if n_l > 0 else 0.0,
            "P20_per_m2": n_l / a if a > 0 else math.nan,
            "B20_per_m2": n_b / a if a > 0 else math.nan,
            "P21_per_m": self.crack_length / a if a > 0 else math.nan,
            "P21_end_to_end_per_m": (sum(b.end_to_end for b in branches) / a) if a > 0
            else math.nan,
            "B22": (self.crack_length / a) * mean_branch if a > 0 else math.nan,
            "crack_length_m": self.crack_length,
            "mean_branch_length_m": mean_branch,
            "area_m2": a,
        }
        for c in DAMAGE_CLASSES:
            out[f"crack_length_{c}_m"] = self.length_by_class.get(c, 0.0)
        classes = self.branch_counts()
        for c in BRANCH_CLASSES:
            out[f"branches_{c.replace(' ', '')}"] = float(classes.get(c, 0))
        return out

    def branch_counts(self) -> dict[str, int]:
        out: dict[str, int] = {c: 0 for c in BRANCH_CLASSES}
        for b in self.branches:
            out[b.branch_class] += 1
        return out


def network(g: CrackGraph, time: float) -> Network:
    """The crack network of the joints broken at or before ``time``."""
    upto = g.breaks_until(time)
    joints = g.break_joint[:upto]
    jv = g.joint_vertices
    adj: dict[int, list[tuple[int, int]]] = {}
    for j in joints.tolist():
        a, b = int(jv[j, 0]), int(jv[j, 1])
        adj.setdefault(a, []).append((b, j))
        adj.setdefault(b, []).append((a, j))
    node_type: dict[int, str] = {}
    for v, nb in adj.items():
        d = len(nb)
        if g.on_boundary[v]:
            node_type[v] = "E"
        elif d == 1:
            node_type[v] = "I"
        elif d == 3:
            node_type[v] = "Y"
        elif d >= 4:
            node_type[v] = "X"
    # clusters: connected pieces of the crack graph (cracks only)
    cluster: dict[int, int] = {}
    n_cluster = 0
    for v in adj:
        if v in cluster:
            continue
        stack = [v]
        cluster[v] = n_cluster
        while stack:
            u = stack.pop()
            for w, _ in adj[u]:
                if w not in cluster:
                    cluster[w] = n_cluster
                    stack.append(w)
        n_cluster += 1
    # branches: walk from every node along each of its unvisited joints
    seen: set[int] = set()
    branches: list[Branch] = []

    def walk(start: int, first: tuple[int, int]) -> Branch:
        verts, js = [start], []
        v, j = first
        while True:
            seen.add(j)
            js.append(j)
            verts.append(v)
            if v in node_type or v == start:
                break
            nxt = [(w, jj) for w, jj in adj[v] if jj not in seen]
            if not nxt:
                break
            v, j = nxt[0]
        ends = (node_type.get(verts[0], ""), node_type.get(verts[-1], ""))
        return Branch(verts, js, ends)

    for v in sorted(node_type):
        for step in adj[v]:
            if step[1] not in seen:
                branches.append(walk(v, step))
    for v in sorted(adj):  # loops with no node on them
        for step in adj[v]:
            if step[1] not in seen:
                b = walk(v, step)
                b.ends = ("", "")
                branches.append(b)
    for b in branches:
        b.cluster = cluster[b.vertices[0]]
        b.length = float(g.joint_length[b.joints].sum())
        b.end_to_end = float(np.hypot(*(g.xy[b.vertices[-1]] - g.xy[b.vertices[0]])))
    feats: dict[int, list[str]] = {c: [] for c in range(n_cluster)}
    for f in g.features:
        for c in sorted({cluster[v] for v in f.vertices.tolist() if v in cluster}):
            feats[c].append(f.key)
    nodes: dict[str, list[int]] = {t: [] for t in NODE_TYPES}
    for v, t in sorted(node_type.items()):
        nodes[t].append(v)
    cls = g.break_class[:upto]
    ln = g.joint_length[joints]
    by = {c: float(ln[cls == k].sum()) for k, c in enumerate(DAMAGE_CLASSES)}
    return Network(time, upto, nodes, branches, feats, g.area, by, float(ln.sum()))


def branch_attributes(g: CrackGraph, b: Branch) -> dict[str, object]:
    """The attributes of a branch for the export: mode, break times, ids."""
    shares, mean_type = class_shares(g, b.joints)
    idx = g.break_index[b.joints]
    times = g.break_time[idx]
    return {
        "branch_class": b.branch_class,
        "end_a": b.ends[0] or "-",
        "end_b": b.ends[1] or "-",
        "cluster": b.cluster,
        "joints": len(b.joints),
        "length_m": b.length,
        "end_to_end_m": b.end_to_end,
        "mode": mode_of(shares),
        "tensile_share": shares["tensile"],
        "shear_share": shares["shear"],
        "mixed_share": shares["mixed"],
        "mean_damage_type": mean_type,
        "first_break_s": float(times.min()) if len(times) else math.nan,
        "last_break_s": float(times.max()) if len(times) else math.nan,
    }


__all__ = ["BRANCH_CLASSES", "Branch", "NODE_TYPES", "Network", "branch_attributes",
           "branch_class", "network"]
