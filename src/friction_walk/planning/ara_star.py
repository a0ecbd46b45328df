"""ARA*, anytime A* with provable bounds on sub-optimality (Likhachev, Gordon and Thrun, NIPS 2003).

Why ARA* (paper section IV-A): a search with the heuristic inflated by ε0 finds a first plan fast,
and each later search with a smaller ε reuses the g values of the previous ones instead of starting
over, so the planner can stop at its time budget with its best plan and a proven bound.

This follows the paper's pseudo-code (its figure 1) step by step:

- ImprovePath expands OPEN in order of fvalue(s) = g(s) + ε·h(s) while fvalue(goal) > min OPEN.
  OPEN is a heapq with lazy deletion: an entry is stale once its g is no longer the state's g.
  Ties go to the smaller h (the deeper state).
- A state whose g decreases while it is in CLOSED goes to INCONS, not back to OPEN, so no state is
  expanded twice in one ImprovePath.
- Between searches ε decreases by Δε (not below 1), OPEN ∪ INCONS is re-keyed with the new ε and
  CLOSED is emptied.
- The bound reported is ε' = min(ε, g(goal) / min over OPEN ∪ INCONS of (g + h)); the search
  ends when ε' = 1 (the plan is optimal).

The paper has one goal state; here a goal *test* defines a virtual goal reached at cost 0 from every
state that passes it, and, as in the paper, g(goal) improves when such a state is expanded.

Requirements for the guarantees: costs ≥ 0 (an infinite cost is no edge), h ≥ 0 with h = 0 on goal
states. With a consistent h (h(s) ≤ c(s, s') + h(s')) every ImprovePath with ε returns a cost
≤ ε × optimal; with an h that is only admissible (``consistent_heuristic=False``) only the
g(goal) / (g + h) part of the bound holds: the bound is that ratio alone, and searches at ε = 1
repeat (each expanding the states improved while closed) until it reaches 1.
h(s) = inf marks a dead end: the state never enters OPEN.
"""

from __future__ import annotations

import gc
import heapq
import math
import time
from collections.abc import Callable, Hashable, Iterable
from dataclasses import dataclass
from typing import Generic, TypeVar

from friction_walk.errors import FrictionWalkError

S = TypeVar("S", bound=Hashable)
INF = math.inf
#: A bound within this of 1 counts as 1: g values are float sums, their ratio can miss by round-off.
BOUND_TOLERANCE = 1e-9

#: Why a search stopped (``SearchResult.stop``).
STOP_OPTIMAL = "optimal"  # the bound reached 1
STOP_EXHAUSTED = "exhausted"  # OPEN emptied without reaching the goal: it is unreachable
STOP_TIME = "time_budget"
STOP_EXPANSIONS = "expansion_limit"


class AraStarError(FrictionWalkError):
    """Bad search parameters or a successor function that breaks ARA*'s assumptions."""


@dataclass(frozen=True)
class AraStarParams:
    """How hard the anytime search tries. The defaults give a fast first plan and ~5 refinements."""

    initial_epsilon: float = 3.0  # ε0 ≥ 1: inflation of the heuristic in the first search
    epsilon_step: float = 0.5  # Δε > 0: how much ε decreases between searches
    time_budget: float | None = None  # [s] wall clock for the whole call; None = unlimited
    max_expansions: int | None = None  # over all searches together; None = unlimited
    consistent_heuristic: bool = True  # h(s) ≤ c(s, s') + h(s') everywhere; False: only admissible

    def __post_init__(self) -> None:
        if not self.initial_epsilon >= 1.0 or math.isinf(self.initial_epsilon):
            raise AraStarError(f"initial_epsilon must be a finite number ≥ 1, got {self.initial_epsilon}")
        if not self.epsilon_step > 0.0:
            raise AraStarError(f"epsilon_step must be > 0, got {self.epsilon_step}")
        if self.time_budget is not None and not self.time_budget >= 0.0:
            raise AraStarError(f"time_budget must be ≥ 0 s or None, got {self.time_budget}")
        if self.max_expansions is not None and self.max_expansions < 0:
            raise AraStarError(f"max_expansions must be ≥ 0 or None, got {self.max_expansions}")


@dataclass(frozen=True)
class Iteration:
    """One anytime solution: the state of the search when an ImprovePath ended."""

    epsilon: float  # the inflation ε this ImprovePath searched with
    bound: float  # proven: cost ≤ bound × optimal cost
    cost: float
    time: float  # [s] from the start of the call
    expansions: int  # all searches so far
    complete: bool  # False: the budget interrupted it (the path improved, its bound is the previous ε)


@dataclass(frozen=True)
class SearchResult(Generic[S]):
    found: bool
    path: tuple[S, ...]  # start ... a state passing the goal test; () when not found
    cost: float  # inf when not found
    epsilon: float  # the sub-optimality bound reached: cost ≤ epsilon × optimal (inf when not found)
    lower_bound: float  # proven lower bound on the optimal cost (inf: the goal is unreachable)
    expansions: int
    iterations: tuple[Iteration, ...]  # the anytime solutions, in order; costs never increase
    time: float  # [s]
    stop: str  # one of the STOP_* values
    reason: str  # why the plan is missing or not proven optimal, in words; "" when optimal

    @property
    def optimal(self) -> bool:
        return self.found and self.epsilon <= 1.0


SuccessorFn = Callable[[S], Iterable[tuple[S, float]]]


def ara_star(start: S, successors: SuccessorFn, heuristic: Callable[[S], float], is_goal: Callable[[S], bool],
             params: AraStarParams = AraStarParams(), successors_take_g: bool = False) -> SearchResult[S]:
    """Search from ``start`` to any state passing ``is_goal``; see the module docstring.

    ``successors(s)`` yields ``(next_state, cost)`` pairs; ``heuristic`` is evaluated once per state.
    With ``successors_take_g`` it is called as ``successors(s, g(s))``: it may then yield nothing
    for a state whose expansion it knows cannot lower any g (one dominated by a state expanded
    before with no larger g, the same successors and costs), which is what expanding it would do.

    Python's cyclic garbage collector is paused during the search: the search allocates and keeps
    hundreds of thousands of small tuples (OPEN entries, states), which hold no reference cycles,
    and each collection would scan all of them again.
    """
    paused = gc.isenabled()
    gc.disable()
    try:
        return _Search(start, successors, heuristic, is_goal, params, successors_take_g).run()
    finally:
        if paused:
            gc.enable()


class _Search(Generic[S]):
    """The search's memory across ImprovePath calls: g, back-pointers, h cache, OPEN, CLOSED, INCONS."""

    def __init__(self, start: S, successors: SuccessorFn, heuristic: Callable[[S], float],
                 is_goal: Callable[[S], bool], params: AraStarParams, successors_take_g: bool = False) -> None:
        self.t0 = time.perf_counter()
        self.params = params
        self.deadline = INF if params.time_budget is None else self.t0 + params.time_budget
        self.max_expansions = INF if params.max_expansions is None else params.max_expansions
        self.successors, self.heuristic, self.is_goal = successors, heuristic, is_goal
        self.take_g = successors_take_g
        self.start = start
        self.eps = float(params.initial_epsilon)
        self.g: dict[S, float] = {start: 0.0}
        self.parent: dict[S, S | None] = {start: None}
        h0 = float(heuristic(start))
        self.h: dict[S, float] = {start: h0}
        # OPEN entries: (fvalue, h, insertion counter, g at insertion, state)
        self.open: list[tuple[float, float, int, float, S]] = [(self.eps * h0, h0, 0, 0.0, start)] if h0 < INF else []
        self.counter = 1
        self.closed: set[S] = set()
        self.incons: set[S] = set()
        self.g_goal = INF
        self.goal_state: S | None = None
        self.expansions = 0

    def improve_path(self) -> str | None:
        """The paper's ImprovePath with the current ε; returns a STOP_* value if the budget cut it short."""
        heap, g, parent, hcache = self.open, self.g, self.parent, self.h
        closed, incons = self.closed, self.incons
        successors, heuristic, is_goal = self.successors, self.heuristic, self.is_goal
        eps, push, pop, clock, take_g = self.eps, heapq.heappush, heapq.heappop, time.perf_counter, self.take_g
        deadline, max_expansions = self.deadline, self.max_expansions
        expansions, counter, g_goal = self.expansions, self.counter, self.g_goal
        stop = None
        try:
            while heap:
                top = heap[0]
                s, gs = top[4], top[3]
                if gs != g[s]:  # stale: s was re-inserted with a smaller g
                    pop(heap)
                    continue
                if top[0] >= g_goal:  # fvalue(goal) ≤ min OPEN: this ε is done
                    break
                if expansions >= max_expansions:
                    stop = STOP_EXPANSIONS
                    break
                if clock() > deadline:
                    stop = STOP_TIME
                    break
                pop(heap)
                closed.add(s)
                expansions += 1
                if is_goal(s):  # its only successor is the virtual goal, at cost 0
                    if gs < g_goal:
                        g_goal = gs
                        self.goal_state = s
                    continue
                for t, c in (successors(s, gs) if take_g else successors(s)):
                    if not c >= 0.0:
                        raise AraStarError(f"transition {s!r} -> {t!r} has cost {c!r}; ARA* needs costs ≥ 0")
                    ng = gs + c
                    if ng < g.get(t, INF):
                        g[t] = ng
                        parent[t] = s
                        if t in closed:
                            incons.add(t)
                            continue
                        ht = hcache.get(t)
                        if ht is None:
                            ht = hcache[t] = float(heuristic(t))
                        if ht < INF:
                            counter += 1
                            push(heap, (ng + eps * ht, ht, counter, ng, t))
        finally:
            self.expansions, self.counter, self.g_goal = expansions, counter, g_goal
        return stop

    def open_entries(self) -> list[tuple[float, float, int, float, S]]:
        g = self.g
        return [e for e in self.open if e[3] == g[e[4]]]

    def lower_bound(self) -> float:
        """min over OPEN ∪ INCONS of g + h, the virtual goal (h = 0) included: ≤ the optimal cost."""
        g, h = self.g, self.h
        lb = min(self.g_goal, min((e[3] + e[1] for e in self.open if e[3] == g[e[4]]), default=INF))
        return min(lb, min((g[s] + h[s] for s in self.incons), default=INF))

    def rekey(self) -> None:
        """OPEN ← OPEN ∪ INCONS keyed with the new ε; CLOSED ← ∅."""
        eps, g, h = self.eps, self.g, self.h
        entries = [(gs + eps * hs, hs, c, gs, s) for _, hs, c, gs, s in self.open_entries()]
        for s in self.incons:
            self.counter += 1
            entries.append((g[s] + eps * h[s], h[s], self.counter, g[s], s))
        heapq.heapify(entries)
        self.open = entries
        self.incons = set()
        self.closed = set()

    def bound(self, eps_done: float) -> float:
        lb = self.lower_bound()
        if self.g_goal == 0.0:
            return 1.0
        ratio = self.g_goal / lb if lb > 0.0 else INF
        bound = min(eps_done, ratio)
        return 1.0 if bound <= 1.0 + BOUND_TOLERANCE else bound

    def path(self) -> tuple[S, ...]:
        out = []
        s: S | None = self.goal_state
        while s is not None:
            out.append(s)
            s = self.parent[s]
            if len(out) > len(self.parent):
                raise AraStarError("back-pointers form a cycle; are there zero-cost cycles with negative round-off?")
        return tuple(reversed(out))

    def run(self) -> SearchResult[S]:
        iterations: list[Iteration] = []
        eps_done = INF  # the ε of the last ImprovePath that ran to completion
        while True:
            stop = self.improve_path()
            if stop is None:
                eps_done = self.eps
            found = self.g_goal < INF
            proven = eps_done if self.params.consistent_heuristic else INF  # ε bounds only with a consistent h
            # a completed ImprovePath at ε = 1 proves the plan optimal: no pass over OPEN needed
            bound = (1.0 if proven <= 1.0 else self.bound(proven)) if found else INF
            if found and (stop is None or not iterations or self.g_goal < iterations[-1].cost):
                iterations.append(Iteration(self.eps, bound, self.g_goal, time.perf_counter() - self.t0,
                                            self.expansions, stop is None))
            if stop is not None:
                break
            if not found:
                stop = STOP_EXHAUSTED
                break
            if bound <= 1.0:
                stop = STOP_OPTIMAL
                break
            self.eps = max(1.0, self.eps - self.params.epsilon_step)
            if self.eps - 1.0 < BOUND_TOLERANCE:
                self.eps = 1.0
            self.rekey()
        elapsed = time.perf_counter() - self.t0
        found = self.g_goal < INF
        if stop == STOP_EXHAUSTED:
            lb = INF
        else:  # proven optimal: the plan's cost is the optimal cost itself
            lb = self.g_goal if stop == STOP_OPTIMAL and bound <= 1.0 else self.lower_bound()
        return SearchResult(found=found, path=self.path() if found else (), cost=self.g_goal,
                            epsilon=bound, lower_bound=lb, expansions=self.expansions,
                            iterations=tuple(iterations), time=elapsed, stop=stop,
                            reason=self.reason(stop, found, bound))

    def reason(self, stop: str, found: bool, bound: float) -> str:
        if stop == STOP_OPTIMAL:
            return ""
        if stop == STOP_EXHAUSTED:
            return (f"the goal is unreachable: all {self.expansions} states reachable from the start were "
                    f"expanded and none passes the goal test")
        if stop == STOP_TIME:
            what = f"the time budget of {self.params.time_budget:g} s ran out"
        else:
            what = f"the limit of {self.params.max_expansions} expansions was reached"
        if not found:
            return f"{what} before any path was found; raise it, or the initial inflation for a faster first plan"
        return f"{what} with a plan proven within {bound:.3g}× the optimal cost; raise it for a better bound"
