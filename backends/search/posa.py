"""Hamiltonian cycles on large sparse graphs by Pósa rotation–extension.

Why: the depth-first search of paths.py backtracks, and on 1,000+ sparse nodes a wrong early
choice is never undone in time; CP-SAT's circuit constraint needs minutes there. Rotation–extension
(Pósa 1976; the basis of the polynomial algorithms for random graphs) never backtracks: it grows
one path, and when the path's end has no unvisited neighbour it *rotates* — for a neighbour
p[i] of the end p[k], the path p[0..i] p[k] p[k-1] … p[i+1] uses the edge (p[k], p[i]) instead
of (p[i], p[i+1]) and ends at p[i+1], which may have unvisited neighbours. Once the path holds
every node, rotations go on until the end is a neighbour of the start: a cycle.

Choices: extend to the unvisited neighbour with the fewest unvisited neighbours (Warnsdorff),
then the cheapest edge; rotate preferring an end that can extend (or close), at random otherwise.
The path starts at a node of least degree (a degree-2 hub of cycle_view is then an endpoint whose
both edges the cycle must use). Restarts with a new random stream when a run stalls.

Representation: the path is a numpy array with the position of every node, so a rotation is one
slice reversal (C speed); everything else is O(degree) per step. Memory is O(n).
"""

from __future__ import annotations

import random
import time
from collections.abc import Callable

import numpy as np

from .graph import CycleGraph


def hamiltonian_cycle(
    graph: CycleGraph,
    deadline: float,
    seed: int = 0,
    stop: Callable[[], bool] | None = None,
) -> list[int] | None:
    """A Hamiltonian cycle of ``graph`` found before ``deadline`` (perf_counter), else None."""
    n = graph.size
    if n < 3:
        return None
    adj = graph.neighbours
    if min(len(a) for a in adj) < 2:
        return None  # a node of degree < 2 is on no cycle
    rng = random.Random(seed)
    steps = 20 * n
    while time.perf_counter() < deadline and not (stop is not None and stop()):
        cycle = _one_run(graph, adj, rng, steps, deadline, stop)
        if cycle is not None:
            return cycle
        steps = int(steps * 1.5)
    return None


def _one_run(graph, adj, rng: random.Random, max_rotations: int, deadline, stop) -> list[int] | None:
    n = graph.size
    cost = graph.cost
    least = min(len(a) for a in adj)
    start = rng.choice([v for v in range(n) if len(adj[v]) == least])
    path = np.empty(n, dtype=np.int64)
    pos = np.full(n, -1, dtype=np.int64)
    free = [len(a) for a in adj]  # unvisited neighbours of each node
    path[0], pos[start], k = start, 0, 1
    for w in adj[start]:
        free[w] -= 1
    rotations = 0
    start_nbrs = set(adj[start])
    while True:
        end = int(path[k - 1])
        if k == n and end in start_nbrs:
            return path.tolist()
        ext = [w for w in adj[end] if pos[w] < 0]
        if ext:
            w = min(ext, key=lambda x: (free[x], rng.random(), cost[end][x]))
            path[k], pos[w] = w, k
            k += 1
            for u in adj[w]:
                free[u] -= 1
            continue
        rotations += 1
        if rotations > max_rotations:
            return None
        if rotations % 64 == 0 and (time.perf_counter() > deadline or (stop is not None and stop())):
            return None
        if k == n:
            targets = start_nbrs
        else:
            targets = {int(w) for w in np.flatnonzero(pos < 0)[:64] for w in adj[w]}
        if not _rotation_search(path, pos, k, adj, targets, SEARCH_DEPTH):
            start_nbrs = _random_rotation(path, pos, k, adj, rng, k == n, start_nbrs)


#: How deep the rotation tree is searched for an end that extends (or closes) the path.
SEARCH_DEPTH = 0
#: The same depth when closing a given full path (close_path): few rotations keep most of its edges.
CLOSE_DEPTH = 3
#: Chance per stuck step that the path is reversed (its start becomes the end that rotates).
REVERSE_RATE = 0.05


def close_path(
    graph: CycleGraph,
    path: list[int],
    deadline: float,
    seed: int = 0,
    stop: Callable[[], bool] | None = None,
) -> list[int] | None:
    """A Hamiltonian cycle from a Hamiltonian path of ``graph`` (every node once, consecutive nodes
    joined by edges) whose ends are not neighbours: Pósa's closing phase alone — rotate an end
    until the two ends are neighbours — else None after 20 n rotations or at ``deadline``.

    Why: a patched 2-matching that needed one missing edge is such a path once that edge is cut
    (matching.py); each rotation trades one edge for another, so the cycle keeps nearly all of it.
    The rotation tree is searched ``CLOSE_DEPTH`` deep for a closing sequence before each random
    rotation (the one ``_one_run`` makes when stuck).
    """
    n = graph.size
    adj = graph.neighbours
    p = np.asarray(path, dtype=np.int64).copy()
    pos = np.empty(n, dtype=np.int64)
    pos[p] = np.arange(n)
    rng = random.Random(seed)
    start_nbrs = set(adj[int(p[0])])
    steps = 0
    while not _rotation_search(p, pos, n, adj, start_nbrs, CLOSE_DEPTH):
        steps += 1
        if steps > 20 * n or (steps % 16 == 0 and (time.perf_counter() > deadline or (stop is not None and stop()))):
            return None
        start_nbrs = _random_rotation(p, pos, n, adj, rng, True, start_nbrs)
    return p.tolist()


def _random_rotation(path, pos, k: int, adj, rng: random.Random, full: bool, start_nbrs: set[int]) -> set[int]:
    """When no end within the searched rotations helps: one random rotation of the end, preferring
    one whose new end can extend (or close) the path, and now and then a reversal, so that the other
    end moves too (the ends reachable with one end fixed can miss every useful node). Returns the
    neighbours of the path's start after it."""
    pivots = [int(pos[w]) for w in adj[int(path[k - 1])] if 0 <= pos[w] < k - 2]
    if not pivots or rng.random() < REVERSE_RATE:
        _reverse(path, pos, 0, k)
        return set(adj[int(path[0])])
    good = [i for i in pivots if _useful(int(path[i + 1]), adj, pos, full, start_nbrs)]
    i = rng.choice(good) if good and rng.random() < 0.9 else rng.choice(pivots)
    _reverse(path, pos, i + 1, k)
    return start_nbrs


def _reverse(path: np.ndarray, pos: np.ndarray, i: int, k: int) -> None:
    """Reverse path[i:k] in place (a rotation about pivot i - 1; its own inverse)."""
    seg = path[i:k][::-1].copy()
    path[i:k] = seg
    pos[seg] = np.arange(i, k)


def _rotation_search(path, pos, k: int, adj, targets: set[int], depth: int) -> bool:
    """Rotate the path until its end is in ``targets``, trying every rotation sequence up to
    ``depth`` deep (depth first, undoing failed branches); False leaves the path unchanged."""
    end = int(path[k - 1])
    if end in targets:
        return True
    if depth == 0:
        return False
    for w in adj[end]:
        i = int(pos[w])
        if 0 <= i < k - 2:
            _reverse(path, pos, i + 1, k)
            if _rotation_search(path, pos, k, adj, targets, depth - 1):
                return True
            _reverse(path, pos, i + 1, k)
    return False


def _useful(v: int, adj, pos, full: bool, start_nbrs: set[int]) -> bool:
    """Whether ``v`` as the new end can extend the path (or close the cycle once it is full)."""
    if full:
        return v in start_nbrs
    return any(pos[w] < 0 for w in adj[v])
