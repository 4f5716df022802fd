"""Genetic operators of section 5, stage 5, as pure functions: each takes a
random generator first and returns a new program, leaving its parents alone.

"There are four operations: reproduction, crossover, addition and extension.
... The crossover is the operation that creates the new programs by
recombining randomly chosen parts of two of the existing best 40 programs ...
The addition operation generates an additional node (randomly generated) from
the root node (fig. 4). The extension operations does likewise but from a
terminal node. The addition and extension operations create the new programs
that are longer than the originals."
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from numba import njit

from handeye.program import ARITY, FIRST_FUNCTION, FUNCTIONS, TERMINALS, _ends_with, subtree_end

N_TERMINALS = len(TERMINALS)
N_FUNCTIONS = len(FUNCTIONS)
INTERNAL_CROSSOVER = 0.9  # Koza (1992): crossover points are functions 90% of the time
SAME, AT_ROOT = -2, -1  # a child's lineage point (_breed_kernel): a copy of its parent; made at its parent's root


@njit(cache=True)
def _grow_into(rng, max_depth, function_probability, min_size, max_size, wanted, out, lengths):
    """Grow trees until ``wanted`` of them have ``min_size`` to ``max_size``
    symbols, back to back into ``out`` (their sizes into ``lengths``), drawing
    from the generator ``rng`` one uniform number u per symbol: the root is a
    function, a node at ``max_depth`` a terminal, any other a function when
    u < ``function_probability``; the same u, rescaled to [0, 1) within its
    branch, picks which function or terminal. A tree that passes ``max_size``
    is abandoned as it grows."""
    kept = 0
    position = 0
    stack = np.empty(4 * max_size + 8, np.int64)
    tree = np.empty(max_size + 1, np.int8)
    while kept < wanted:
        size = 0
        stack[0] = 1
        top = 1
        too_big = False
        while top > 0:
            top -= 1
            depth = stack[top]
            if size >= max_size:
                too_big = True
                break
            u = rng.random()
            if depth == 1:
                function = True
            elif depth < max_depth:
                function = u < function_probability
                u = u / function_probability if function else (u - function_probability) / (1.0 - function_probability)
            else:
                function = False
            if function:
                code = FIRST_FUNCTION + min(int(u * N_FUNCTIONS), N_FUNCTIONS - 1)
                tree[size] = code
                for _ in range(ARITY[code]):
                    stack[top] = depth + 1
                    top += 1
            else:
                tree[size] = min(int(u * N_TERMINALS), N_TERMINALS - 1)
            size += 1
        if too_big or size < min_size:
            continue
        _copy(tree, 0, size, out, position)
        lengths[kept] = size
        position += size
        kept += 1


def _grown(rng: np.random.Generator, wanted: int, min_size: int, max_size: int, max_depth: int, function_probability: float):
    """``wanted`` trees grown from ``rng``: (trees back to back, their lengths)."""
    out = np.empty(wanted * max_size, np.int8)
    lengths = np.empty(wanted, np.int64)
    _grow_into(rng, max_depth, function_probability, min_size, max_size, wanted, out, lengths)
    return out, lengths


def grow_many(rng: np.random.Generator, count: int, min_size: int, max_size: int, max_depth: int = 5, function_probability: float = 0.6) -> list[np.ndarray]:
    """``count`` random trees by Koza's grow method (the root always a function,
    then functions with ``function_probability`` above the depth limit), kept
    when they have ``min_size`` to ``max_size`` symbols. Each symbol takes one
    number from ``rng`` as it grows (:func:`_grow_into`), so the trees depend
    on its seed alone."""
    if min_size > max_size:
        raise ValueError("min_size must not exceed max_size")
    out, lengths = _grown(rng, count, min_size, max_size, max_depth, function_probability)
    offsets = np.concatenate([[0], np.cumsum(lengths)])
    return [out[offsets[k] : offsets[k + 1]].copy() for k in range(count)]


def random_program(rng: np.random.Generator, min_size: int = 40, max_size: int = 100, max_depth: int = 5) -> np.ndarray:
    """A random program of ``min_size`` to ``max_size`` symbols (stage 1: "Each
    individual has at least 40 symbols")."""
    if min_size > max_size:
        raise ValueError("min_size must not exceed max_size")
    return grow_many(rng, 1, min_size, max_size, max_depth)[0]


def initial_population(rng: np.random.Generator, size: int, min_size: int = 40, max_size: int = 100) -> list[np.ndarray]:
    """``size`` distinct random programs ("We check that there is no duplication")."""
    codes, offsets = initial_flat(rng, size, min_size, max_size)
    return [codes[offsets[k] : offsets[k + 1]].copy() for k in range(size)]


@njit(cache=True)
def _tree_hash(tree):
    """FNV-1a over a program's symbols and its length (a key for :func:`_accept_distinct`)."""
    h = np.uint64(14695981039346656037)
    for symbol in tree:
        h = (h ^ np.uint64(symbol + 1)) * np.uint64(1099511628211)
    return (h ^ np.uint64(tree.shape[0])) * np.uint64(1099511628211)


@njit(cache=True)
def _accept_distinct(trees, lengths, codes, offsets, count, table, hashes):
    """Append to the flat population ``codes``/``offsets`` (``count`` programs so far) each
    of the grown ``trees`` (back to back, ``lengths``) that is not already in
    it, in order, until it is full; returns the new count. ``table``: an open-addressing
    hash set of population indices (-1 free), ``hashes`` their keys."""
    mask = table.shape[0] - 1
    start = 0
    wanted = offsets.shape[0] - 1
    for k in range(lengths.shape[0]):
        tree = trees[start : start + lengths[k]]
        start += lengths[k]
        if count >= wanted:
            break
        h = _tree_hash(tree)
        slot = np.int64(h & np.uint64(mask))
        duplicate = False
        while table[slot] >= 0:
            j = table[slot]
            if hashes[j] == h and offsets[j + 1] - offsets[j] == tree.shape[0]:
                same = True
                for i in range(tree.shape[0]):
                    if codes[offsets[j] + i] != tree[i]:
                        same = False
                        break
                if same:
                    duplicate = True
                    break
            slot = (slot + 1) & mask
        if duplicate:
            continue
        table[slot] = count
        hashes[count] = h
        _copy(tree, 0, tree.shape[0], codes, offsets[count])
        offsets[count + 1] = offsets[count] + tree.shape[0]
        count += 1
    return count


GROW_DEPTH = 5  # the initial population's depth limit
GROW_FUNCTIONS = 0.6  # and the chance of a function below the root and above that limit
LEAST_GROWN_SHARE = 1e-3  # initial sizes that fewer of the grown trees have are refused (the population could not be grown)


def _by_size(max_depth: int, leaf: float, inner_leaf: float, root_function: float, inner_function: float) -> np.ndarray:
    """A weight of each tree size (n = 0 .. the largest) as :func:`_grow_into` grows trees, convolved by depth: a
    node at ``max_depth`` is a terminal of weight ``leaf``; the root a function, each of weight ``root_function``;
    any other node a terminal of weight ``inner_leaf`` or a function of weight ``inner_function`` each
    (chances give the size distribution, numbers of choices the count of distinct trees; read-only)."""
    largest = 1
    for _ in range(max_depth - 1):
        largest = 1 + int(ARITY.max()) * largest
    below = np.zeros(largest + 1)
    below[1] = leaf
    with np.errstate(over="ignore", invalid="ignore"):
        for depth in range(max_depth - 1, 0, -1):
            here = np.zeros(largest + 1)
            if depth > 1:
                here[1] = inner_leaf
            weight = root_function if depth == 1 else inner_function
            for code in range(FIRST_FUNCTION, FIRST_FUNCTION + N_FUNCTIONS):
                children = np.zeros(largest + 1)
                children[0] = 1.0
                for _ in range(int(ARITY[code])):
                    children = np.convolve(children, below)[: largest + 1]
                here[1:] += weight * children[:-1]
            below = np.nan_to_num(here, nan=np.inf)  # counts too large for a float are inf, not wrong
    below.flags.writeable = False
    return below


@functools.lru_cache(maxsize=8)
def grown_sizes(max_depth: int = GROW_DEPTH, function_probability: float = GROW_FUNCTIONS) -> np.ndarray:
    """P(size = n), n = 0 .. the largest, of the trees :func:`_grow_into` grows (its size limits aside): a node
    at ``max_depth`` a terminal, the root a function, any other a function with ``function_probability``, each
    function alike (read-only)."""
    return _by_size(max_depth, 1.0, 1.0 - function_probability, 1.0 / N_FUNCTIONS, function_probability / N_FUNCTIONS)


@functools.lru_cache(maxsize=8)
def distinct_trees(max_depth: int = GROW_DEPTH) -> np.ndarray:
    """How many distinct trees of each size (n = 0 .. the largest) the grow method can make (float: the
    astronomical counts of large sizes are inf; read-only)."""
    return _by_size(max_depth, float(N_TERMINALS), float(N_TERMINALS), 1.0, 1.0)


def _in_range(by_size: np.ndarray, min_size: int, max_size: int) -> float:
    return float(by_size[max(min_size, 0) : min(max_size, len(by_size) - 1) + 1].sum())


def grown_size_share(min_size: int, max_size: int) -> float:
    """The share of grown trees (:func:`grown_sizes`) with ``min_size`` to ``max_size`` symbols."""
    return _in_range(grown_sizes(), min_size, max_size)


def check_initial_sizes(min_size: int, max_size: int, population: int = 0) -> None:
    """Refuse initial sizes the grow method would take too long to meet, or that have fewer distinct trees than a
    ``population`` of distinct programs needs (a ValueError saying why)."""
    if min_size > max_size:
        raise ValueError("min_size must not exceed max_size")
    distinct = _in_range(distinct_trees(), min_size, max_size)
    if population and distinct < population:
        raise ValueError(f"initial sizes {min_size} to {max_size}: only {distinct:,.0f} distinct programs have that many symbols, "
                         f"fewer than the population of {population:,} distinct programs needs")
    share = grown_size_share(min_size, max_size)
    if share < LEAST_GROWN_SHARE:
        median = int(np.searchsorted(np.cumsum(grown_sizes()), 0.5))
        raise ValueError(f"initial sizes {min_size} to {max_size}: only {share:.2g} of the trees grown to depth {GROW_DEPTH} have that many symbols, "
                         f"and a population needs at least {LEAST_GROWN_SHARE:g} (their median is {median} symbols, the most {len(grown_sizes()) - 1})")


def initial_flat(rng: np.random.Generator, size: int, min_size: int = 40, max_size: int = 100) -> tuple[np.ndarray, np.ndarray]:
    """:func:`initial_population` as one flat batch (codes, offsets): trees grown as
    :func:`grow_many` grows them, duplicates dropped in order, then grown again for
    what they left short. Sizes that too few grown trees have are refused (:func:`check_initial_sizes`)."""
    check_initial_sizes(min_size, max_size, size)
    max_size = min(max_size, len(grown_sizes()) - 1)  # no grown tree is larger: the buffers need no more
    codes = np.empty(size * max_size, np.int8)
    offsets = np.zeros(size + 1, np.int64)
    slots = 1
    while slots < 2 * size:
        slots *= 2
    table = np.full(slots, -1, np.int64)
    hashes = np.zeros(size, np.uint64)
    count = 0
    while count < size:
        trees, lengths = _grown(rng, size - count, min_size, max_size, GROW_DEPTH, GROW_FUNCTIONS)
        count = _accept_distinct(trees, lengths, codes, offsets, count, table, hashes)
    return codes[: offsets[size]], offsets


def _crossover_point(rng: np.random.Generator, program: np.ndarray) -> int:
    functions = np.flatnonzero(program >= FIRST_FUNCTION)
    terminals = np.flatnonzero(program < FIRST_FUNCTION)
    if len(functions) and (not len(terminals) or rng.random() < INTERNAL_CROSSOVER):
        return int(rng.choice(functions))
    return int(rng.choice(terminals))


def crossover(rng: np.random.Generator, receiver: np.ndarray, donor: np.ndarray, max_size: int | None = None) -> np.ndarray:
    """The receiver with one random subtree replaced by a random subtree of the donor."""
    for _ in range(8):
        a = _crossover_point(rng, receiver)
        b = _crossover_point(rng, donor)
        child = np.concatenate([receiver[:a], donor[b : subtree_end(donor, b)], receiver[subtree_end(receiver, a) :]])
        if max_size is None or len(child) <= max_size:
            return child
    return receiver.copy()


def _new_node(rng: np.random.Generator, kept: np.ndarray) -> np.ndarray:
    """A random function node whose arguments are ``kept`` (at a random place) and new random terminals."""
    code = FIRST_FUNCTION + int(rng.integers(N_FUNCTIONS))
    arity = int(ARITY[code])
    slot = int(rng.integers(arity))
    parts = [np.array([code], dtype=np.int8)]
    for k in range(arity):
        parts.append(kept if k == slot else np.array([rng.integers(N_TERMINALS)], dtype=np.int8))
    return np.concatenate(parts)


def addition(rng: np.random.Generator, program: np.ndarray) -> np.ndarray:
    """Fig. 4a: a new random function node above the root; the old program is one
    of its arguments, the others new random terminals."""
    return _new_node(rng, program)


def extension(rng: np.random.Generator, program: np.ndarray) -> np.ndarray:
    """Fig. 4b: the same at a random terminal: it becomes one argument of a new
    random function node whose other arguments are new random terminals."""
    terminals = np.flatnonzero(program < FIRST_FUNCTION)
    at = int(rng.choice(terminals))
    return np.concatenate([program[:at], _new_node(rng, program[at : at + 1]), program[at + 1 :]])


# -- the whole of stage 5 in one compiled loop --------------------------------
@njit(cache=True)
def _by_kind(codes, offsets, order, functions):
    """For each program k: ``order[offsets[k]:]`` its function nodes' places in order, then its terminals';
    ``functions[k]`` how many function nodes it has."""
    for k in range(offsets.shape[0] - 1):
        start, stop = offsets[k], offsets[k + 1]
        count = 0
        for i in range(start, stop):
            if codes[i] >= FIRST_FUNCTION:
                count += 1
        functions[k] = count
        f, t = start, start + count
        for i in range(start, stop):
            if codes[i] >= FIRST_FUNCTION:
                order[f] = i
                f += 1
            else:
                order[t] = i
                t += 1


@njit(cache=True)
def _pick_point(order, functions, start, stop, u_kind, u_where):
    """A crossover point of the program ``codes[start:stop]`` (``order`` and its ``functions`` as
    :func:`_by_kind` makes them): a function node with probability 0.9 if there is one, else a terminal;
    the ``int(u_where * count)``-th of that kind, from the left."""
    terminals = (stop - start) - functions
    want_function = functions > 0 and (terminals == 0 or u_kind < INTERNAL_CROSSOVER)
    if want_function:
        return order[start + int(u_where * functions)]
    return order[start + functions + int(u_where * terminals)]


@njit(cache=True)
def _copy(source, start, stop, out, position):
    """``out[position : position + stop - start] = source[start:stop]``, element by element: numba compiles a
    slice assignment with its shape-mismatch message, lengthening a cold start for a check these copies (the
    lengths equal by construction) never need."""
    for i in range(stop - start):
        out[position + i] = source[start + i]


@njit(cache=True)
def _copy_cover(cover, start, stop, out_cover, position):
    """The parents' coverage of ``codes[start:stop]`` to ``out_cover[position:]`` (nothing when there is none)."""
    if cover.shape[0] > 0:
        _copy(cover, start, stop, out_cover, position)


@njit(cache=True)
def _zero_cover(out_cover, position, count):
    """New symbols: no run entered them."""
    if out_cover.shape[0] > 0:
        out_cover[position : position + count] = 0


@njit(cache=True)
def _breed_kernel(codes, offsets, n_cross, n_add, n_ext, max_size, uniform, out, out_offsets, cover, out_cover, parent, point):
    """Children of stage 5 (the elite copied, then crossover, addition and
    extension), drawing every random choice from ``uniform`` in order.

    Each child's lineage: ``parent[c]`` the elite program it was made from (the
    receiver of a crossover), ``point[c]`` where it differs from it (the index,
    within the parent, of the one subtree replaced or extended), ``SAME`` when it
    is a copy, ``AT_ROOT`` when it differs at the root (addition). ``cover``
    (parallel to ``codes``, or empty: none): the parents' coverage, carried to
    ``out_cover`` for every symbol kept, 0 for every new one."""
    n = offsets.shape[0] - 1
    ends = np.empty(codes.shape[0], np.int64)
    stack = np.empty(codes.shape[0] + 1, np.int64)
    for k in range(n):
        _ends_with(codes, offsets[k], offsets[k + 1], ends, stack)
    order = np.empty(codes.shape[0], np.int64)
    functions = np.empty(n, np.int64)
    _by_kind(codes, offsets, order, functions)
    cursor = 0
    position = 0
    child = 0
    for k in range(n):  # reproduction
        size = offsets[k + 1] - offsets[k]
        _copy(codes, offsets[k], offsets[k + 1], out, position)
        _copy_cover(cover, offsets[k], offsets[k + 1], out_cover, position)
        parent[child], point[child] = k, SAME
        position += size
        child += 1
        out_offsets[child] = position
    for _ in range(n_cross):
        a = int(uniform[cursor] * n)
        b = int(uniform[cursor + 1] * (n - 1))
        cursor += 2
        if b >= a:
            b += 1  # two different parents
        sa, ea = offsets[a], offsets[a + 1]
        sb, eb = offsets[b], offsets[b + 1]
        made = False
        for _attempt in range(8):
            pa = _pick_point(order, functions[a], sa, ea, uniform[cursor], uniform[cursor + 1])
            pb = _pick_point(order, functions[b], sb, eb, uniform[cursor + 2], uniform[cursor + 3])
            cursor += 4
            size = (pa - sa) + (ends[pb] - pb) + (ea - ends[pa])
            if size <= max_size:
                _copy(codes, sa, pa, out, position)
                _copy_cover(cover, sa, pa, out_cover, position)
                position += pa - sa
                _copy(codes, pb, ends[pb], out, position)
                _zero_cover(out_cover, position, ends[pb] - pb)
                position += ends[pb] - pb
                _copy(codes, ends[pa], ea, out, position)
                _copy_cover(cover, ends[pa], ea, out_cover, position)
                position += ea - ends[pa]
                made = True
                parent[child], point[child] = a, pa - sa
                break
        if not made:
            _copy(codes, sa, ea, out, position)
            _copy_cover(cover, sa, ea, out_cover, position)
            parent[child], point[child] = a, SAME
            position += ea - sa
        child += 1
        out_offsets[child] = position
    for kind in range(2):  # 0: addition at the root, 1: extension at a terminal
        for _ in range(n_add if kind == 0 else n_ext):
            p = int(uniform[cursor] * n)
            cursor += 1
            sp, ep = offsets[p], offsets[p + 1]
            code = FIRST_FUNCTION + int(uniform[cursor] * N_FUNCTIONS)
            arity = ARITY[code]
            slot = int(uniform[cursor + 1] * arity)
            cursor += 2
            parent[child] = p
            if ep - sp + arity > max_size:  # growing would pass the cap: the parent is copied
                _copy(codes, sp, ep, out, position)
                _copy_cover(cover, sp, ep, out_cover, position)
                point[child] = SAME
                position += ep - sp
            else:
                if kind == 0:
                    at, stop = sp, ep  # the whole program becomes the kept argument
                else:
                    terminals = (ep - sp) - functions[p]
                    at = order[sp + functions[p] + int(uniform[cursor] * terminals)]  # the t-th terminal from the left
                    cursor += 1
                    stop = at + 1
                point[child] = AT_ROOT if kind == 0 else at - sp
                _copy(codes, sp, at, out, position)
                _copy_cover(cover, sp, at, out_cover, position)
                position += at - sp
                _zero_cover(out_cover, position, arity + stop - at)  # the new node, its arity - 1 new terminals and the kept argument
                out[position] = code
                position += 1
                for j in range(arity):
                    if j == slot:
                        _copy(codes, at, stop, out, position)
                        position += stop - at
                    else:
                        out[position] = int(uniform[cursor] * N_TERMINALS)
                        cursor += 1
                        position += 1
                _copy(codes, stop, ep, out, position)
                _copy_cover(cover, stop, ep, out_cover, position)
                position += ep - stop
            child += 1
            out_offsets[child] = position
    return cursor


def breed_population(rng: np.random.Generator, elite: list[np.ndarray], crossovers: int, additions: int, extensions: int, max_size: int) -> list[np.ndarray]:
    """Stage 5 in one compiled loop: the elite, then ``crossovers`` crossover
    children of two different elite programs, ``additions`` by addition and
    ``extensions`` by extension, every choice drawn from ``rng`` (the counts
    and sizes checked by :func:`breed_lineage`)."""
    codes = np.concatenate(elite).astype(np.int8)
    offsets = np.concatenate([[0], np.cumsum([len(p) for p in elite])]).astype(np.int64)
    bred = breed_lineage(rng, codes, offsets, crossovers, additions, extensions, max_size)
    return [bred.codes[bred.offsets[k] : bred.offsets[k + 1]].copy() for k in range(len(bred.offsets) - 1)]


def positions(offsets: np.ndarray, indices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Where the programs ``indices`` of a flat population lie in its codes, in that order (one index a symbol),
    and the offsets of those programs gathered into a flat population of their own."""
    indices = np.asarray(indices, np.int64)
    starts = offsets[indices]
    out_offsets = np.zeros(len(indices) + 1, np.int64)
    np.cumsum(offsets[indices + 1] - starts, out=out_offsets[1:])
    where = np.arange(out_offsets[-1], dtype=np.int64) + np.repeat(starts - out_offsets[:-1], out_offsets[1:] - out_offsets[:-1])
    return where, out_offsets


_NO_COVER = np.zeros(0, np.uint8)


@dataclass(frozen=True)
class Bred:
    """A bred population (flat) and each child's lineage (:func:`breed_lineage`)."""

    codes: np.ndarray
    offsets: np.ndarray
    parent: np.ndarray  # (N,) int64: the elite program each child was made from
    point: np.ndarray  # (N,) int64: where, within its parent, it differs (SAME: nowhere; AT_ROOT: at the root)
    cover: np.ndarray  # parallel to codes: the parents' coverage of each kept symbol, 0 for new ones (empty: none given)

    def sources(self, parent_cover: np.ndarray, parent_offsets: np.ndarray) -> np.ndarray:
        """(N,) int64: the parent whose outcome each child has without a run (:meth:`inherits`), else -1 (the
        ``source`` of :meth:`handeye.simulator.execute.Simulator.run_flat`)."""
        return np.where(self.inherits(parent_cover, parent_offsets), self.parent, -1)

    def inherits(self, parent_cover: np.ndarray, parent_offsets: np.ndarray) -> np.ndarray:
        """(N,) bool: the children that run exactly as their parent, since they differ from it only inside a
        subtree its run never entered (``parent_cover``, parallel to the parents' codes, from the parents' runs
        on the world, or the episodes, the children will run on)."""
        point = self.point
        entered = np.ones(len(point), bool)
        inside = point >= 0
        entered[inside] = parent_cover[parent_offsets[self.parent[inside]] + point[inside]] != 0
        return (point == SAME) | (inside & ~entered)


def breed_flat(rng: np.random.Generator, codes: np.ndarray, offsets: np.ndarray, crossovers: int, additions: int, extensions: int, max_size: int) -> tuple[np.ndarray, np.ndarray]:
    """:func:`breed_population` on a flat population (codes, offsets), returning
    one: the same children from the same draws, without a list of arrays."""
    bred = breed_lineage(rng, codes, offsets, crossovers, additions, extensions, max_size)
    return bred.codes, bred.offsets


def breed_lineage(rng: np.random.Generator, codes: np.ndarray, offsets: np.ndarray, crossovers: int, additions: int, extensions: int, max_size: int,
                  cover: np.ndarray | None = None) -> Bred:
    """:func:`breed_flat` with each child's lineage, and (given the parents' ``cover``) the coverage a child
    that :meth:`Bred.inherits` its parent's run has: the same children from the same draws."""
    n = len(offsets) - 1
    if min(crossovers, additions, extensions) < 0 or (crossovers and n < 2):
        raise ValueError("breeding needs non-negative counts and, for crossover, two elite programs")
    if int((offsets[1:] - offsets[:-1]).max()) > max_size:  # guards the kernel's memory: children are written into max_size slots
        raise ValueError("an elite program is larger than max_size")
    count = n + crossovers + additions + extensions
    uniform = rng.random(2 * n + 34 * crossovers + 8 * (additions + extensions) + 8)
    out = np.empty(count * (max_size + 8), np.int8)
    out_offsets = np.zeros(count + 1, np.int64)
    parent, point = np.empty(count, np.int64), np.empty(count, np.int64)
    codes = np.ascontiguousarray(codes, dtype=np.int8)
    if cover is not None and (cover.dtype != np.uint8 or cover.shape != codes.shape):  # guards the kernel's memory: read per symbol
        raise ValueError(f"cover must be a uint8 array of the codes' shape {codes.shape}, got {cover.dtype} {cover.shape}")
    cover = _NO_COVER if cover is None else np.ascontiguousarray(cover)
    out_cover = np.empty(out.shape[0], np.uint8) if cover.shape[0] else _NO_COVER
    _breed_kernel(codes, np.asarray(offsets, np.int64), crossovers, additions, extensions, max_size, uniform, out, out_offsets, cover, out_cover, parent, point)
    end = out_offsets[-1]
    return Bred(out[:end].copy(), out_offsets, parent, point, out_cover[:end].copy() if cover.shape[0] else _NO_COVER)
