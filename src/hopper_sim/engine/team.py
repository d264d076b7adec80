"""Workers that stay in one parallel region for a whole kernel call and meet at barriers.

Numba starts and joins its threads at every parallel loop, and a velocity Verlet step needs
two (the forces, then their reduction): on this 2-core machine the pair of loops costs about
6 us a step on 2 threads and 3 us on 1, against 0.6 us for two barriers of a team that stays
in one loop (``prange`` over the workers) for all of a call's steps.

Numba has no atomic operations on the CPU: the intrinsics below emit LLVM's, sequentially
consistent, which also fence the compiler and the processor, so what a worker wrote before a
barrier is what every worker reads after it. A barrier spins a little, then yields the core
(``sched_yield``): with more threads than free cores a waiting worker must not hold the core
that the worker it waits for needs.

A barrier needs every worker running at once. Numba's omp and workqueue layers give each
thread one iteration of a ``prange`` with as many iterations as threads; a layer that may run
two iterations in turn on one thread (TBB's) would leave the first waiting for ever. A call
therefore begins with ``rendezvous``, which gives up after a bounded wait, and the caller then
falls back to a parallel loop per phase.
"""

from __future__ import annotations

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic

# sync[...]: arrivals at barriers so far; the rendezvous' arrivals (GAVE_UP once given up)
BARRIER, RENDEZVOUS = range(2)
SYNC_SLOTS = 2
GAVE_UP = -(1 << 40)
SPINS_BEFORE_YIELD = 2000  # polls of a barrier (about 1 us) before it yields the core
RENDEZVOUS_POLLS = 20000   # yields and polls before the rendezvous gives up (about 20 ms)



@intrinsic
def _sched_yield(typingctx):
    """The C library's sched_yield(), declared by name in the caller's module so that the
    caller can be cached (a ``types.ExternalFunction`` counts as a dynamic global)."""
    def codegen(context, builder, sig, args):
        fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(ir.IntType(32), []),
                                            "sched_yield")
        return builder.call(fn, [])
    return types.int32(), codegen


@intrinsic
def cycles(typingctx):
    """The processor's time-stamp counter (LLVM's ``readcyclecounter``: rdtsc on x86), which
    ticks at a constant rate on every core: what a worker's chunks cost, to share the chunks
    out by (``plan``), for a few cycles a reading."""
    def codegen(context, builder, sig, args):
        fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(ir.IntType(64), []),
                                            "llvm.readcyclecounter")
        return builder.call(fn, [])
    return types.int64(), codegen


def _element_pointer(context, builder, array_type, array, index):
    ary = context.make_array(array_type)(context, builder, array)
    return cgutils.get_item_pointer(context, builder, array_type, ary, [index])


@intrinsic
def atomic_add(typingctx, array, index, value):
    """array[index] += value atomically (int64 array); returns the value before."""
    def codegen(context, builder, sig, args):
        ptr = _element_pointer(context, builder, sig.args[0], args[0], args[1])
        return builder.atomic_rmw("add", ptr, args[2], "seq_cst")
    return types.int64(array, index, value), codegen


@intrinsic
def atomic_load(typingctx, array, index):
    """array[index], read atomically (int64 array)."""
    def codegen(context, builder, sig, args):
        ptr = _element_pointer(context, builder, sig.args[0], args[0], args[1])
        return builder.load_atomic(ptr, "seq_cst", 8)
    return types.int64(array, index), codegen


@intrinsic
def atomic_swap_if(typingctx, array, index, expected, value):
    """array[index] = value if it holds ``expected``, atomically; returns the value before."""
    def codegen(context, builder, sig, args):
        ptr = _element_pointer(context, builder, sig.args[0], args[0], args[1])
        pair = builder.cmpxchg(ptr, args[2], args[3], "seq_cst", "seq_cst")
        return builder.extract_value(pair, 0)
    return types.int64(array, index, expected, value), codegen


@njit(cache=True)
def rendezvous(sync, workers, polls):
    """True for every worker once all ``workers`` have arrived; False for every one (those
    waiting and any that arrive later) if they had not after ``polls`` yields of the first."""
    if atomic_add(sync, RENDEZVOUS, 1) < 0:
        return False
    for _ in range(polls):
        seen = atomic_load(sync, RENDEZVOUS)
        if seen >= workers:
            return True
        if seen < 0:
            return False
        _sched_yield()
    while True:  # give up, unless the last worker arrives while we try
        seen = atomic_load(sync, RENDEZVOUS)
        if seen >= workers:
            return True
        if seen < 0 or atomic_swap_if(sync, RENDEZVOUS, seen, GAVE_UP) == seen:
            return False


@njit(cache=True, inline="always")
def barrier(sync, workers, passed):
    """Wait until every worker has reached this barrier, the call's ``passed``-th (from 0; all
    workers pass the same barriers in the same order); returns passed + 1."""
    atomic_add(sync, BARRIER, 1)
    target = workers * (passed + 1)
    spins = 0
    while atomic_load(sync, BARRIER) < target:
        spins += 1
        if spins > SPINS_BEFORE_YIELD:
            _sched_yield()
    return passed + 1


# Sharing the chunks out. Each worker takes a run of neighbouring chunks. A chunk's contacts
# reach into the chunks beside it in index (the fill numbers the particles bottom to top), and
# across a boundary between two workers every step moves cache lines from one core to the
# other: the positions one worker wrote and the other reads, the force buffers one zeroes and
# the other fills. The list rebuild splits the particles into contiguous halves too. With four
# chunks on two workers, even against odd made three such boundaries, runs make one: on the
# 2-core reference machine the static bed's kernel went from 1.66 to 1.76 times one thread
# and the flowing hopper's kernel and rebuilds from 1.63, 1.38, 1.12 to 1.78, 1.66, 1.30 at
# t = 1, 4, 7 s (flowing states timed in alternating segments).
# The chunks' costs differ most while a fill settles (the bed in the low chunks costs up to
# four times the grains still falling in the high ones), so the runs' lengths follow the
# measured costs. Which worker takes a chunk changes no result.
COST_COLUMNS = 8     # cost[c] is a cache line of int64: workers write only their own chunks' rows
PLAN_STEPS = 200     # steps of measured cost before the chunks are shared out again: a fill's
                     # costs shift over thousands of steps, while 16 steps' cycles are noisy
                     # enough to move a boundary back and forth in a flow whose costs are even
PLAN_GAIN = 0.05     # a new share must cut the busiest worker's cost by this fraction: a chunk
                     # that moves leaves its data in the other core's cache


def blocks(nchunk, workers):
    """The share before any cost is measured: runs of neighbouring chunks as even as the
    chunk count allows, worker 0 taking the lowest."""
    workers = max(1, min(workers, nchunk))
    return (np.arange(nchunk, dtype=np.int64) * workers) // nchunk


def _best_runs(cost, workers):
    """The split of the chunks, in order, into ``workers`` non-empty runs whose costliest run
    costs least (the linear partition problem, by dynamic programming over the chunk count:
    exact, and at most a few thousand operations for the chunk counts a scene allows). Returns
    the owner of each chunk, worker w taking the w-th run."""
    n = cost.size
    prefix = np.concatenate(([0.0], np.cumsum(cost)))
    # best[k, j]: the least costliest run splitting chunks 0..j-1 into k runs; cut[k, j] the
    # start of the last of them
    best = np.full((workers + 1, n + 1), np.inf)
    cut = np.zeros((workers + 1, n + 1), np.int64)
    best[0, 0] = 0.0
    for k in range(1, workers + 1):
        for j in range(k, n - (workers - k) + 1):
            for i in range(k - 1, j):
                worst = max(best[k - 1, i], prefix[j] - prefix[i])
                if worst < best[k, j]:
                    best[k, j], cut[k, j] = worst, i
    owner = np.empty(n, np.int64)
    j = n
    for k in range(workers, 0, -1):
        i = cut[k, j]
        owner[i:j] = k - 1
        j = i
    return owner


def plan(cost, owner, workers):
    """A share of the chunks by their measured costs (any non-negative numbers, ``cost[c]``):
    the runs of neighbouring chunks whose costliest costs least (``_best_runs``). Returns
    ``owner`` itself unless the busiest worker's cost falls by more than PLAN_GAIN."""
    cost = np.asarray(cost, dtype=float)
    workers = min(workers, cost.size)
    if workers <= 1 or cost.sum() <= 0.0:
        return owner
    busiest_now = np.bincount(owner, weights=cost, minlength=workers).max()
    if busiest_now * (1.0 - PLAN_GAIN) <= max(cost.sum() / workers, cost.max()):
        return owner  # no share could gain enough: the common case, for the price of a sum
    share = _best_runs(cost, workers)
    if np.bincount(share, weights=cost, minlength=workers).max() >= (1.0 - PLAN_GAIN) * busiest_now:
        return owner
    return share
