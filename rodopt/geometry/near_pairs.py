"""The pairs of points within a distance of each other, by a grid of cubes (numpy alone).

scipy.spatial.cKDTree.query_pairs gives the same set, but importing scipy.spatial costs a
fresh process about 0.1 s (it brings scipy.special and the distance and transform modules),
more than the search itself on a rod's samples. Points are binned into cubes of side r; a
pair within r lies in one cube or in two neighbouring ones, so each cube is paired with
itself and with 13 of its 26 neighbours (the other 13 are the same pairs seen from the
other side), and the candidates are kept where the distance is at most r. From TREE_FROM
points on, or wherever scipy.spatial is loaded already, the tree is used: it is faster by
more than its import costs there (a rod's samples at 10^5 elements: the whole search 0.11 s
against 0.25 s); the cubes win only where they spare that import.
"""

from __future__ import annotations

import sys

import numpy as np

# one of each pair of opposite neighbours: the first nonzero component positive
_HALF = np.array([(a, b, c) for a in (-1, 0, 1) for b in (-1, 0, 1) for c in (-1, 0, 1)
                  if (a, b, c) > (0, 0, 0)], np.int64)
_KEY_LIMIT = 2**62  # cube keys as one int64: grids beyond this go to scipy's tree
_CHUNK = 1 << 22  # candidate pairs examined at a time (memory ~ 100 bytes each)
TREE_FROM = 20_000  # points from which scipy's tree searches (measured: module doc)


def pairs_within(points: np.ndarray, r: float) -> np.ndarray:
    """The pairs (i, j), i < j, of rows of ``points`` ((n, 3)) with |p_i - p_j| <= r, as an
    (m, 2) array in no particular order (the set scipy's ``cKDTree(points).query_pairs(r,
    output_type="ndarray")`` gives, up to rounding at distance exactly r)."""
    p = np.asarray(points, float)
    empty = np.empty((0, 2), np.intp)
    if len(p) < 2 or not r >= 0:
        return empty
    if len(p) >= TREE_FROM or "scipy.spatial" in sys.modules:
        return _tree(p, r)
    side = r if r > 0 else 1.0  # r = 0: coincident points share a cube whatever its side
    cell = np.floor((p - p.min(axis=0)) / side).astype(np.int64) + 1  # >= 1: neighbours >= 0
    dims = cell.max(axis=0) + 2
    if float(np.prod(dims.astype(float))) >= _KEY_LIMIT:
        return _tree(p, r)
    stride = np.array([dims[1] * dims[2], dims[2], 1], np.int64)
    key = cell @ stride
    order = np.argsort(key, kind="stable")
    cubes, start, count = np.unique(key[order], return_index=True, return_counts=True)
    found = [_pairs_between(p, order, start, count, np.arange(len(cubes)), np.arange(len(cubes)), r, same=True)]
    for offset in _HALF @ stride:
        target = cubes + offset
        at = np.minimum(np.searchsorted(cubes, target), len(cubes) - 1)
        hit = np.flatnonzero(cubes[at] == target)
        if len(hit):
            found.append(_pairs_between(p, order, start, count, hit, at[hit], r, same=False))
    out = np.concatenate(found)  # the cubes' own pairs at least: never an empty list
    return np.sort(out, axis=1) if len(out) else empty


def _tree(p: np.ndarray, r: float) -> np.ndarray:
    from scipy.spatial import cKDTree

    return cKDTree(p).query_pairs(r, output_type="ndarray").astype(np.intp)


def _pairs_between(p, order, start, count, a, b, r, *, same: bool) -> np.ndarray:
    """The pairs within r of a point of cube a[k] and one of cube b[k] (over k); where
    ``same`` (a = b), each unordered pair of distinct points once."""
    na, nb = count[a], count[b]
    if same:
        keep = na > 1
        a, b, na, nb = a[keep], b[keep], na[keep], nb[keep]
    sizes = na * nb
    out = []
    ends = np.cumsum(sizes)
    first = 0
    while first < len(sizes):  # whole cube pairs, about _CHUNK candidates at a time
        last = max(first + 1, int(np.searchsorted(ends, (ends[first] - sizes[first]) + _CHUNK, side="right")))
        k = np.arange(first, last)
        rep = sizes[k]
        owner = np.repeat(k, rep)
        local = np.arange(int(rep.sum())) - np.repeat(np.cumsum(rep) - rep, rep)
        ia, ib = local // nb[owner], local % nb[owner]
        if same:
            upper = ia < ib
            owner, ia, ib = owner[upper], ia[upper], ib[upper]
        i, j = order[start[a[owner]] + ia], order[start[b[owner]] + ib]
        d = p[i] - p[j]
        near = np.einsum("ij,ij->i", d, d) <= r * r
        out.append(np.stack([i[near], j[near]], axis=1))
        first = last
    return np.concatenate(out) if out else np.empty((0, 2), np.intp)
