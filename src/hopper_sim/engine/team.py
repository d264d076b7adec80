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


# Sharing the chunks out. The chunks' costs differ most while a fill settles: its numbering runs
# bottom to top, so the bed in the low chunks costs up to four times the grains still falling
# in the high ones, and no fixed share suits every stage (even chunks against odd: the busiest
# worker at 1.02-1.25 times the mean through the thesis fill, benchmarks/chunk_costs.py). Which
# worker takes a chunk changes no result, so the share may follow the measured costs.
COST_COLUMNS = 8     # cost[c] is a cache line of int64: workers write only their own chunks' rows
PLAN_STEPS = 200     # steps of measured cost before the chunks are shared out again: a fill's
                     # costs shift over thousands of steps, while 16 steps' cycles are noisy
                     # enough to swap chunks back and forth in a flow whose shares are even
PLAN_GAIN = 0.05     # a new share must cut the busiest worker's cost by this fraction: a chunk
                     # that moves leaves its data in the other core's cache


def round_robin(nchunk, workers):
    """The share before any cost is measured: chunk c to worker c mod workers (with the fill's
    numbering, each worker gets chunks from the bottom to the top)."""
    return np.arange(nchunk, dtype=np.int64) % max(1, workers)


def plan(cost, owner, workers):
    """A share of the chunks by their measured costs (any non-negative numbers, ``cost[c]``):
    the longest-processing-time rule, each chunk in turn from the costliest to the worker with
    least so far, the new groups kept on the workers that hold most of their cost now. Returns
    ``owner`` itself unless the busiest worker's cost falls by more than PLAN_GAIN."""
    cost = np.asarray(cost, dtype=float)
    if workers <= 1 or cost.sum() <= 0.0:
        return owner
    busiest_now = np.bincount(owner, weights=cost, minlength=workers).max()
    if busiest_now * (1.0 - PLAN_GAIN) <= max(cost.sum() / workers, cost.max()):
        return owner  # no share could gain enough: the common case, for the price of a sum
    load = np.zeros(workers)
    group = np.empty_like(owner)
    for c in np.argsort(-cost, kind="stable"):
        g = int(np.argmin(load))
        group[c] = g
        load[g] += cost[c]
    if load.max() >= (1.0 - PLAN_GAIN) * busiest_now:
        return owner
    # Each new group to the worker holding most of its cost now, the costliest groups first.
    kept = np.array([[cost[(group == g) & (owner == w)].sum() for w in range(workers)]
                     for g in range(workers)])
    worker_of = np.full(workers, -1)
    free = np.ones(workers, bool)
    for g in np.argsort(-load, kind="stable"):
        w = int(np.argmax(np.where(free, kept[g], -1.0)))
        worker_of[g] = w
        free[w] = False
    return worker_of[group].astype(np.int64)
