"""Separation for the groups MIP (groups.py): the cuts between LP solves, as a mixin of GroupsModel.

Three families, cheapest first (all valid for every route, see groups.py):
- cluster cuts x(δ(∪T)) ≥ 2 from Stoer–Wagner on the cluster graph (``cluster_cut``);
- node-level cuts x(δ(S)) ≥ 2(y_i + y_j − 1) and ≥ 2·y_i on the support's components and on the
  Stoer–Wagner phase cuts of the node graph (``node_cuts``);
- x(δ(S)) ≥ 2·y(S ∩ C_k) separated exactly by max flow between every pair of clusters
  (``flow_cuts``), used once the others find nothing: these make the root LP tight on GTSPLIB.

Every cut is handed to HiGHS in its sparsest equivalent form (``crossing_row``): on a complete
graph the edges crossing a small node set outnumber the edges inside it by far, and HiGHS'
presolve of the MIP, which checks no time limit, spent 15 s of a 15 s limit on 4.6 million
nonzeros of crossing rows (40d198).
"""

from __future__ import annotations

import time

import numpy as np

from ..disjoint_sets import DisjointSets

#: Above this many nodes ``node_cuts`` tests the support's components only: Stoer–Wagner's phases
#: hold an n × n matrix (216 MB at 5,200 nodes).
PHASE_CUT_MAX_NODES = 2000


class GroupsSeparation:
    """Cut separation over a GroupsModel's arrays (tails, heads, cluster, y_col, num_nodes, k, directed)."""

    def cluster_cut(self, clusters: set[int]):
        """x(edges leaving the union of ``clusters``) ≥ 2 (arcs: ≥ 1)."""
        inside = np.isin(self.cluster, list(clusters))
        return self.crossing_row(inside, {}, 1.0 if self.directed else 2.0)

    def crossing_row(self, inside: np.ndarray, y_coef: dict[int, float], const: float):
        """The row x(δ(S)) + Σ coef_v·y_v ≥ const (arcs: δ⁺(S)) for S = ``inside``, in its sparsest form.

        With the degree rows x(δ(S)) = f·y(T) − f·x(E(T)) for T = S and for T = its complement
        (f = 2 for edges, 1 for arcs; E(T) the edges or arcs inside T), so the same cut may be
        stated on the edges inside either side: the same LP, with fewer nonzeros when a side is
        small. A required node's y is the constant 1.
        """
        f = 1.0 if self.directed else 2.0
        t_in, h_in = inside[self.tails], inside[self.heads]
        crossing = (t_in & ~h_in) if self.directed else (t_in ^ h_in)
        best_side, best_nnz = None, int(crossing.sum())
        grouped = np.zeros(self.num_nodes, bool)
        grouped[self.grouped] = True
        for side in (inside, ~inside):
            nnz = int((side[self.tails] & side[self.heads]).sum()) + int((side & grouped).sum())
            if nnz < best_nnz:
                best_side, best_nnz = side, nnz
        coef = dict(y_coef)
        if best_side is None:
            edges, edge_val = np.flatnonzero(crossing), 1.0
        else:
            edges, edge_val = np.flatnonzero(best_side[self.tails] & best_side[self.heads]), -f
            for v in np.flatnonzero(best_side):
                coef[int(v)] = coef.get(int(v), 0.0) + f
        ys, vals = [], []
        for v, a in coef.items():
            if v in self.y_col:
                if a != 0.0:
                    ys.append(self.y_col[v])
                    vals.append(a)
            else:
                const -= a  # a required node: y = 1
        idx = np.r_[edges, np.asarray(ys, np.int64)].astype(np.int64)
        return const, np.inf, idx, np.r_[np.full(len(edges), edge_val), np.asarray(vals, float)]

    def y_values(self, x: np.ndarray) -> np.ndarray:
        """Each node's selection in the point ``x`` (1 for a required node)."""
        y = np.ones(self.num_nodes)
        y[self.grouped] = x[len(self.tails):]
        return y

    def flow_cuts(self, x: np.ndarray, deadline: float | None, limit: int = 200):
        """Violated x(δ(S)) ≥ 2·y(S ∩ C_k) cuts, found exactly by max flow for each pair of clusters.

        The route leaves from the chosen node of cluster C_k and must reach cluster C_h, so for
        every S that misses C_h the edges leaving S carry 2·y(S ∩ C_k) (arcs: y(S ∩ C_k)). With a
        source joined to each i ∈ C_k at capacity 2·y_i and C_h contracted into the sink, a
        minimum cut below 2 (the y of a cluster sum to 1) is such an S. scipy's max flow takes
        integer capacities: values are scaled by 10⁶ and floored, and every cut found is re-checked
        with the true values. Without scipy: no flow cuts.
        """
        try:
            from scipy.sparse import csr_matrix
            from scipy.sparse.csgraph import maximum_flow
        except ImportError:
            return []
        n = self.num_nodes
        y = self.y_values(x)
        factor = 1.0 if self.directed else 2.0
        on = np.flatnonzero(x[: len(self.tails)] > 1e-9)
        t, h, w = self.tails[on], self.heads[on], x[on]
        if not self.directed:
            t, h, w = np.r_[t, h], np.r_[h, t], np.r_[w, w]
        source, sink = n, n + 1
        found: dict[frozenset[int], tuple] = {}
        for c_h in range(self.k):
            into = np.isin(np.arange(n), self._clusters()[c_h])
            tt, hh = np.where(into[t], sink, t), np.where(into[h], sink, h)
            keep = tt != hh
            for c_k in range(self.k):
                if c_k == c_h or len(found) >= limit:
                    continue
                if deadline is not None and time.perf_counter() >= deadline:
                    return list(found.values())
                members = [v for v in self._clusters()[c_k] if y[v] > 1e-9]
                caps = np.r_[w[keep], factor * y[members]]
                rows = np.r_[tt[keep], np.full(len(members), source)]
                cols = np.r_[hh[keep], members]
                cap = csr_matrix((np.floor(caps * 1e6).astype(np.int64).astype(np.int32), (rows, cols)),
                                 shape=(n + 2, n + 2))
                cap.sum_duplicates()
                res = maximum_flow(cap, source, sink)
                if res.flow_value / 1e6 >= factor - 1e-6:
                    continue
                nodes = {v for v in _reachable(cap, res.flow, source) if v < n}
                cut = self._fan_cut(nodes, c_k, x, y)
                if cut is not None:
                    found.setdefault(frozenset(nodes), cut)
        return list(found.values())

    def _fan_cut(self, nodes: set[int], c_k: int, x: np.ndarray, y: np.ndarray):
        """x(δ(S)) − 2·y(S ∩ C_k) ≥ 0 (arcs: out(S) − y(S ∩ C_k) ≥ 0), if the point violates it."""
        inside = np.zeros(self.num_nodes, bool)
        inside[list(nodes)] = True
        crossing = inside[self.tails] & ~inside[self.heads] if self.directed else inside[self.tails] ^ inside[self.heads]
        idx = np.flatnonzero(crossing)
        factor = 1.0 if self.directed else 2.0
        chosen = [v for v in self._clusters()[c_k] if inside[v]]
        if not chosen or float(x[idx].sum()) >= factor * float(y[chosen].sum()) - 1e-6:
            return None
        return self.crossing_row(inside, {int(v): -factor for v in chosen}, 0.0)

    def node_cuts(self, x: np.ndarray, deadline: float | None, limit: int = 60):
        """Violated node-level generalized subtour cuts of an LP point, from Stoer–Wagner's phase cuts.

        For a node set S with i ∈ S and j ∉ S the route crosses δ(S) twice whenever both are chosen:
        x(δ(S)) ≥ 2·(y_i + y_j − 1); and x(δ(S)) ≥ 2·y_i when a whole cluster lies outside S (the
        route must reach it). Each phase's cut is tested with the largest such right-hand side.
        """
        n = self.num_nodes
        y = self.y_values(x)
        on = np.flatnonzero(x[: len(self.tails)] > 1e-9)
        t_on, h_on, x_on = self.tails[on], self.heads[on], x[on]
        found: dict[frozenset[int], tuple] = {}
        for piece in _pieces(n, t_on, h_on):  # the support's components first
            if deadline is not None and time.perf_counter() >= deadline:
                return list(found.values())
            inside = np.zeros(n, bool)
            inside[piece] = True
            cut = self._violated(inside, float(x_on[inside[t_on] != inside[h_on]].sum()), y)
            if cut is not None:
                found.setdefault(cut[0], cut[1])
        if n > PHASE_CUT_MAX_NODES:  # the phases need an n × n matrix
            return list(found.values())
        w = np.zeros((n, n))
        np.add.at(w, (t_on, h_on), x_on)
        w = w + w.T
        members = [[v] for v in range(n)]
        active = list(range(n))
        while len(active) > 1 and len(found) < limit:
            if deadline is not None and time.perf_counter() >= deadline:
                break
            sub = w[np.ix_(active, active)]
            key = sub[0].copy()
            added = np.zeros(len(active), bool)
            added[0] = True
            prev, last = 0, 0
            for _ in range(len(active) - 1):
                cand = np.where(added, -np.inf, key)
                prev, last = last, int(np.argmax(cand))
                added[last] = True
                key += sub[last]
            value = float(w[active[last]].sum() - w[active[last], active[last]])
            inside = np.zeros(n, bool)
            inside[members[active[last]]] = True
            cut = self._violated(inside, value, y)
            if cut is not None:
                found.setdefault(cut[0], cut[1])
            keep, gone = active[prev], active[last]
            w[keep] += w[gone]
            w[:, keep] += w[:, gone]
            w[keep, keep] = 0.0
            members[keep] += members[gone]
            active.remove(gone)
        return list(found.values())

    def _violated(self, inside: np.ndarray, value: float, y: np.ndarray):
        """The node-level cut of the node set ``inside`` (a mask) when x(δ(S)) = ``value`` violates it."""
        if inside.all():
            return None
        i = int(np.flatnonzero(inside)[np.argmax(y[inside])])
        j = int(np.flatnonzero(~inside)[np.argmax(y[~inside])])
        counts = np.bincount(self.cluster[inside], minlength=self.k)  # every node has a cluster
        whole_out = bool((counts == 0).any())
        whole_in = bool((counts == self._cluster_sizes()).any())
        options = [(2 * (y[i] + y[j] - 1), (i, j))]
        if whole_out:
            options.append((2 * y[i], (i,)))
        if whole_in:
            options.append((2 * y[j], (j,)))
        rhs, who = max(options, key=lambda o: o[0])
        if value >= rhs - 1e-6:
            return None
        factor = 1.0 if self.directed else 2.0
        side = inside if 2 * int(inside.sum()) <= self.num_nodes else ~inside
        key = frozenset(np.flatnonzero(side).tolist())
        return key, self.crossing_row(inside, {int(v): -factor for v in who}, -factor if len(who) == 2 else 0.0)

    def _cluster_sizes(self) -> np.ndarray:
        if not hasattr(self, "_sizes"):
            self._sizes = np.bincount(self.cluster, minlength=self.k)
        return self._sizes

    def _clusters(self) -> list[list[int]]:
        if not hasattr(self, "_cl"):
            self._cl = [list(np.flatnonzero(self.cluster == c)) for c in range(self.k)]
        return self._cl


def _reachable(cap, flow, source: int) -> set[int]:
    """Nodes reachable from ``source`` in the residual graph of a max flow (the source side of a min cut)."""
    residual = (cap - flow).tocsr()
    residual.data[residual.data < 0] = 0
    residual.eliminate_zeros()
    seen, stack = {source}, [source]
    while stack:
        v = stack.pop()
        for w in residual.indices[residual.indptr[v] : residual.indptr[v + 1]]:
            if w not in seen:
                seen.add(int(w))
                stack.append(int(w))
    return seen


def _pieces(n: int, tails: np.ndarray, heads: np.ndarray) -> list[list[int]]:
    """Connected components (node lists) of the graph on n nodes with these edges."""
    sets = DisjointSets(n)
    for a, b in zip(tails.tolist(), heads.tolist()):
        sets.union(a, b)
    out: dict[int, list[int]] = {}
    for v in range(n):
        out.setdefault(sets.find(v), []).append(v)
    return list(out.values())
