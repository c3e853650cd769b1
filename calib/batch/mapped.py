"""One compiled program over the members of a batch: the leaves of the arguments that differ
between members are stacked on a leading axis, the others passed once, and the program maps
the members itself.

    mapped = Mapped(fit_program, static, lockstep=1, per_member=2)
    outs, compile_s, run_s = mapped.run([(u0, norms, data, token), ...], capacity=8)
    # outs: per member, fn(static, *its args)'s outputs (numpy)

Inside the program the members go `lockstep` at a time through `jax.vmap`, the groups one
after another in a loop whose count is an argument (`lax.fori_loop` over ceil(n / lockstep)
groups). So a program built for `capacity` members runs any number up to it (a refit of some
of them reuses the first solve's program) and computes only the groups that hold members;
capacities are powers of two (`bucket`), so batches of similar size share a program too. A
vmapped `while_loop` runs until the slowest member of its group is done; the others are
masked (computed, their state kept), so lockstep > 1 costs a group its slowest member's steps.
Each member's outputs are its own: nothing in the program reduces over members, so a member
that fails (a non-finite residual, a singular step) leaves the others' results as they are.

Which leaves differ is found by comparing the members' leaves (the first `per_member`
arguments are always taken per member) and is remembered per program (function, static value, argument tree and
shapes): the set only grows, so a later batch whose members happen to agree on a leaf runs
the program an earlier batch compiled, and a second batch of the same size compiles nothing.
"""

from __future__ import annotations

import importlib
import time

import jax
import jax.numpy as jnp
import numpy as np

from ..solve import programs
from ..solve.programs import ahead, compiled

_VARYING: dict = {}   # program key -> the indices of the leaves taken per member


def _program(spec, groups, args):
    """fn(static, *member's args) for every member of `args` (its varying leaves stacked),
    `groups` groups of `width` members; returns the outputs stacked over the capacity."""
    module, name, static, mask, width = spec
    fn = getattr(importlib.import_module(module), name)
    leaves, tree = jax.tree_util.tree_flatten(args)
    varying = [x for x, m in zip(leaves, mask) if m]
    capacity = varying[0].shape[0]

    def member(part):
        it = iter(part)
        whole = [next(it) if m else x for x, m in zip(leaves, mask)]
        return fn(static, *jax.tree_util.tree_unflatten(tree, whole))

    def group(g, out):
        at = g * width
        if width == 1:     # one member: its own program, without a batch axis
            one = member([jax.lax.dynamic_index_in_dim(v, at, keepdims=False) for v in varying])
            res = jax.tree_util.tree_map(lambda r: r[None], one)
        else:
            res = jax.vmap(member)([jax.lax.dynamic_slice_in_dim(v, at, width) for v in varying])
        return jax.tree_util.tree_map(
            lambda o, r: jax.lax.dynamic_update_slice_in_dim(o, r.astype(o.dtype), at, 0),
            out, res)

    shapes = jax.eval_shape(member, [v[0] for v in varying])
    out = jax.tree_util.tree_map(lambda s: jnp.zeros((capacity,) + s.shape, s.dtype), shapes)
    return jax.lax.fori_loop(0, groups, group, out)


def bucket(n: int) -> int:
    """The capacity a program for n members is built with: the next power of two, so that
    batches of 5 to 8 members share one program (the groups past the members are not run;
    only the stacked inputs are padded)."""
    return programs.bucket(n)


def _dtype(x) -> np.dtype:
    return np.dtype(x.dtype) if hasattr(x, "dtype") else np.result_type(x)


def _same(a, b) -> bool:
    if a is b:
        return True
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and a.dtype == b.dtype and bool(np.array_equal(a, b))


class Mapped:
    """`fn(static, *args)` (a module-level function; `static` hashable with an exact repr, as
    calib.solve.programs wants it) over members, `lockstep` of them at a time."""

    def __init__(self, fn, static, lockstep: int = 1, per_member: int = 1):
        if isinstance(lockstep, bool) or not isinstance(lockstep, int) or lockstep < 1:
            raise ValueError(f"lockstep = {lockstep!r}: must be an integer >= 1")
        self.fn, self.static, self.lockstep = fn, static, lockstep
        self.per_member = per_member    # leading arguments always taken per member

    def _stacked(self, members: list, capacity: int) -> tuple:
        """(spec, the args with the varying leaves stacked over `capacity` (padded with the
        last member), groups): what `_program` takes."""
        flat = [jax.tree_util.tree_flatten(m) for m in members]
        tree = flat[0][1]
        for k, (_, t) in enumerate(flat):
            if t != tree:
                raise ValueError(f"member {k}: its arguments' structure differs from member "
                                 "0's; a batch's members share one program")
        columns = list(zip(*(leaves for leaves, _ in flat)))
        shapes = tuple((np.shape(c[0]), _dtype(c[0]).name) for c in columns)
        key = (self.fn.__module__, self.fn.__qualname__, self.static, tree, shapes)
        own = len(jax.tree_util.tree_leaves(members[0][:self.per_member]))
        varying = set(_VARYING.get(key, ())) | set(range(own))
        varying |= {j for j, c in enumerate(columns) if not all(_same(c[0], x) for x in c[1:])}
        _VARYING[key] = frozenset(varying)
        width = min(self.lockstep, capacity)
        capacity = -(-capacity // width) * width
        pad = lambda c: list(c) + [c[-1]] * (capacity - len(c))
        leaves = [np.stack([np.asarray(x) for x in pad(c)]) if j in varying else c[0]
                  for j, c in enumerate(columns)]
        mask = tuple(j in varying for j in range(len(columns)))
        spec = (self.fn.__module__, self.fn.__qualname__, self.static, mask, width)
        groups = jnp.asarray(-(-len(members) // width), jnp.int32)
        return spec, jax.tree_util.tree_unflatten(tree, leaves), groups

    def ahead(self, members: list, capacity: int | None = None) -> None:
        """Start compiling the program `run` would take for these members (their shapes)."""
        spec, args, groups = self._stacked(members, bucket(capacity or len(members)))
        ahead(_program, spec, groups, args)

    def run(self, members: list, capacity: int | None = None) -> tuple[list, float, float]:
        """(per member its outputs (numpy), compile seconds, run seconds) of fn over
        `members` (each its args tuple, of one structure and shapes), in one program built
        for `bucket(capacity)` members (default: as many as given; more members than that
        are run that many at a time)."""
        capacity = bucket(capacity or len(members))
        outs, compile_s, run_s = [], 0.0, 0.0
        for at in range(0, len(members), capacity):
            part = members[at:at + capacity]
            spec, args, groups = self._stacked(part, capacity)
            t0 = time.perf_counter()
            program = compiled(_program, spec, groups, args)
            t1 = time.perf_counter()
            out = jax.tree_util.tree_map(np.asarray,
                                         jax.block_until_ready(program(groups, args)))
            t2 = time.perf_counter()
            compile_s, run_s = compile_s + t1 - t0, run_s + t2 - t1
            outs += [jax.tree_util.tree_map(lambda x, k=k: x[k], out) for k in range(len(part))]
        return outs, compile_s, run_s
