"""Topology of polygon meshes for the importer: neighbours, edge loops, components, rings.

Pure numpy/scipy. Meshes are (F, k) polygon index arrays over n vertices (quads for MakeHuman).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import breadth_first_order, connected_components


def polygon_edges(polys: np.ndarray) -> np.ndarray:
    """Unique undirected edges (E, 2), smaller index first, of (F, k) polygons."""
    k = polys.shape[1]
    e = np.concatenate([polys[:, [j, (j + 1) % k]] for j in range(k)])
    e.sort(axis=1)
    return np.unique(e, axis=0)


def adjacency(n: int, edges: np.ndarray) -> sp.csr_matrix:
    """Symmetric 0/1 (n, n) adjacency of ``edges``."""
    a = sp.coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(n, n))
    return (a + a.T).tocsr()


def boundary_edges(polys: np.ndarray) -> np.ndarray:
    """Edges (B, 2) used by exactly one polygon."""
    k = polys.shape[1]
    e = np.concatenate([polys[:, [j, (j + 1) % k]] for j in range(k)])
    e.sort(axis=1)
    uniq, count = np.unique(e, axis=0, return_counts=True)
    return uniq[count == 1]


def boundary_loops(polys: np.ndarray) -> list[np.ndarray]:
    """The closed boundary loops of a manifold polygon mesh, each as an ordered vertex array.
    ValueError when a boundary vertex has other than two boundary edges (not a manifold)."""
    edges = boundary_edges(polys)
    nxt: dict[int, list[int]] = {}
    for a, b in edges:
        nxt.setdefault(int(a), []).append(int(b))
        nxt.setdefault(int(b), []).append(int(a))
    bad = [v for v, nb in nxt.items() if len(nb) != 2]
    if bad:
        raise ValueError(f"boundary vertex {bad[0]} has {len(nxt[bad[0]])} boundary edges: expected 2")
    loops, seen = [], set()
    for start in nxt:
        if start in seen:
            continue
        loop, prev, cur = [start], None, start
        while True:
            seen.add(cur)
            a, b = nxt[cur]
            step = a if a != prev else b
            if step == start:
                break
            loop.append(step)
            prev, cur = cur, step
        loops.append(np.asarray(loop, dtype=np.int64))
    return loops


class QuadTopology:
    """Vertex neighbours and vertex-to-face incidence of a quad mesh, for edge-loop walks."""

    def __init__(self, quads: np.ndarray, n_vertices: int):
        if quads.shape[1] != 4:
            raise ValueError(f"QuadTopology: polygons of {quads.shape[1]} vertices: expected quads")
        self.quads = quads
        self.n = n_vertices
        self.edges = polygon_edges(quads)
        self.adj = adjacency(n_vertices, self.edges)
        inc = sp.coo_matrix((np.ones(quads.size), (quads.ravel(), np.repeat(np.arange(len(quads)), 4))),
                            shape=(n_vertices, len(quads))).tocsr()
        self.vertex_faces = inc

    def neighbours(self, v: int) -> np.ndarray:
        return self.adj.indices[self.adj.indptr[v]:self.adj.indptr[v + 1]]

    def faces_of(self, v: int) -> np.ndarray:
        return self.vertex_faces.indices[self.vertex_faces.indptr[v]:self.vertex_faces.indptr[v + 1]]

    def share_face(self, a: int, b: int) -> bool:
        return bool(np.intersect1d(self.faces_of(a), self.faces_of(b)).size)

    def edge_loop(self, a: int, b: int, max_len: int = 100000) -> np.ndarray | None:
        """The edge loop through edge (a, b): at each regular (valence 4) vertex go on along the
        edge that shares no face with the incoming one. The loop as an ordered vertex array
        starting at a, or None when it meets an irregular vertex before closing."""
        loop = [a, b]
        while len(loop) < max_len:
            prev, cur = loop[-2], loop[-1]
            nb = self.neighbours(cur)
            if nb.size != 4:
                return None
            touching = np.unique(self.quads[self.faces_of(cur)][np.any(self.quads[self.faces_of(cur)] == prev, axis=1)])
            ahead = [int(c) for c in nb if c != prev and c not in touching]
            if len(ahead) != 1:
                return None
            if ahead[0] == loop[0]:
                return np.asarray(loop, dtype=np.int64)
            loop.append(ahead[0])
        return None


def component_of(adj: sp.csr_matrix, seed: int, removed: np.ndarray) -> np.ndarray:
    """(n,) bool: the vertices reachable from ``seed`` without passing the ``removed`` ones."""
    keep = ~removed
    sub = sp.diags(keep.astype(float)) @ adj @ sp.diags(keep.astype(float))
    order = breadth_first_order(sub.tocsr(), seed, directed=False, return_predecessors=False)
    out = np.zeros(adj.shape[0], dtype=bool)
    out[order] = True
    return out


def hop_distance(adj: sp.csr_matrix, sources: np.ndarray, allowed: np.ndarray | None = None) -> np.ndarray:
    """Graph hops (n,) from the nearest of ``sources`` (inf where unreachable), moving only
    through ``allowed`` vertices (all by default)."""
    n = adj.shape[0]
    dist = np.full(n, np.inf)
    frontier = np.zeros(n, dtype=bool)
    frontier[sources] = True
    dist[frontier] = 0
    ok = np.ones(n, dtype=bool) if allowed is None else allowed.copy()
    step = 0
    while frontier.any():
        step += 1
        reach = (adj @ frontier.astype(float)) > 0
        new = reach & ok & ~np.isfinite(dist)
        dist[new] = step
        frontier = new
    return dist


def n_components(polys: np.ndarray, n: int) -> int:
    count, _ = connected_components(adjacency(n, polygon_edges(polys)), directed=False)
    used = np.zeros(n, dtype=bool)
    used[polys.ravel()] = True
    return int(count - np.count_nonzero(~used))


def surface_distance(adj: sp.csr_matrix, points: np.ndarray, sources: np.ndarray) -> np.ndarray:
    """Shortest distance (n,) m along the mesh's edges from the nearest of ``sources``."""
    from scipy.sparse.csgraph import dijkstra

    a = adj.tocoo()
    length = np.linalg.norm(points[a.row] - points[a.col], axis=1)
    graph = sp.csr_matrix((length, (a.row, a.col)), shape=adj.shape)
    return dijkstra(graph, directed=False, indices=np.asarray(sources), min_only=True)


def midline(points: np.ndarray, verts: np.ndarray, tol: float) -> np.ndarray:
    """The vertices of ``verts`` within ``tol`` of the plane x = 0."""
    return verts[np.abs(points[verts, 0]) <= tol]
