"""A bounded local search after the shortest-remain pass: pair relocation across robots.

The greedy pass decides one stop at a time; this pass looks at whole stop lists. For each
job in turn (in pickup-window order) it takes the job's pickup and delivery out of its
robot's list and puts them back where the pair adds the least travel: on any robot of the
search, pickup before delivery, with every stop still inside its window (a stop the greedy
pass served late keeps its lateness as its deadline: no stop gets later than it was),
within ``slots`` and ``capacity_kg`` everywhere along the list, and with the battery
forecast (above ``reserve`` plus the way to the charger after every stop). Putting the pair
back where it was is always possible, so a pass never makes the schedule worse; a move is
taken only if it saves travel. Passes repeat until one saves nothing or the step budget
is spent.

Times follow the OR-Tools convention: a robot serves each stop as early as its window and
its previous stop allow (``arrive = max(window opens, previous departure + travel)``),
waiting where it must; routes are open (they end at the last stop).

Cost: the candidate positions of a pickup are the stops whose times lie within
``reach_s`` before its window and its window's close (bisection on the arrival times), the
delivery positions those up to the delivery window's close; a position whose pickup detour
alone costs more than the best found so far is skipped. The work is counted in *steps*
(one candidate position pair examined) against a budget given by the caller, so the
result does not depend on the machine's speed.
"""

from __future__ import annotations

import bisect
import math
import random
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

INF = math.inf
_EPS = 1e-6


@dataclass
class SearchRoute:
    """One robot's stop list in the search.

    ``nodes`` are ``2 * job`` (pickup) and ``2 * job + 1`` (delivery); the robot leaves
    ``start_place`` at ``start_s``. ``battery``, ``reserve`` and ``drain_per_s`` as in
    :class:`~executive.jobs.RobotSpec`.
    """

    nodes: list[int]
    start_place: int
    start_s: float
    capacity_kg: float
    slots: int
    battery: float = 1.0
    reserve: float = 0.0
    drain_per_s: float = 0.0
    arr: list[float] = field(default_factory=list)
    lat: list[float] = field(default_factory=list)
    kg: list[float] = field(default_factory=list)
    cnt: list[int] = field(default_factory=list)
    travel_s: float = 0.0


@dataclass(frozen=True)
class SearchResult:
    """What the search did: ``moves`` relocations (``moved`` maps a job index to
    ``(from route, to route)`` for those that changed robot; ``touched`` the routes that
    changed), ``saved_s`` travel saved, ``steps`` spent, ``passes`` run."""

    moves: int
    moved: dict[int, tuple[int, int]]
    touched: frozenset[int]
    saved_s: float
    steps: int
    passes: int


class PairRelocation:
    """The search state: routes, node data and the travel table.

    ``travel_s`` is the place-to-place table, ``place``/``opens``/``closes`` are per node
    (the deadline already relaxed to the greedy arrival for late stops), ``kg`` and
    ``count`` the load change at each node; ``to_charger_s`` per place (``None``: no
    battery forecast).
    """

    def __init__(
        self,
        *,
        travel_s: np.ndarray,
        service_s: float,
        place: Sequence[int],
        opens: Sequence[float],
        closes: Sequence[float],
        kg: Sequence[float],
        routes: list[SearchRoute],
        to_charger_s: Sequence[float] | None = None,
        reach_s: float = 1800.0,
    ) -> None:
        self.T = travel_s.tolist()
        self.s = float(service_s)
        self.place = list(place)
        self.e = list(opens)
        self.close = list(closes)
        self.w = list(kg)
        self.routes = routes
        self.to_charger = None if to_charger_s is None else list(to_charger_s)
        self.reach_s = reach_s
        self.steps = 0
        self.where: dict[int, int] = {}
        for r, route in enumerate(routes):
            for node in route.nodes:
                if node % 2 == 0:
                    self.where[node // 2] = r
            self._recompute(route)

    # ------------------------------------------------------------------ route data

    def _recompute(self, route: SearchRoute) -> None:
        """Arrival, latest arrival, load and travel of a whole route."""
        n = len(route.nodes)
        route.arr = [0.0] * n
        route.lat = [0.0] * n
        route.kg = [0.0] * n
        route.cnt = [0] * n
        self._forward(route, 0, n - 1)
        self._backward(route, n - 1, 0)
        self._loads(route, 0, n - 1)
        T, place = self.T, self.place
        q, travel = route.start_place, 0.0
        for node in route.nodes:
            travel += T[q][place[node]]
            q = place[node]
        route.travel_s = travel

    def _forward(self, route: SearchRoute, start: int, until: int) -> bool:
        """Re-time from index ``start`` (at least through ``until``) until nothing
        changes; False if a stop misses its deadline."""
        nodes, arr, T, place, e, close, s = route.nodes, route.arr, self.T, self.place, \
            self.e, self.close, self.s
        if start == 0:
            t, q = route.start_s, route.start_place
        else:
            t, q = arr[start - 1] + s, place[nodes[start - 1]]
        ok = True
        for k in range(start, len(nodes)):
            node = nodes[k]
            p = place[node]
            a = t + T[q][p]
            if a < e[node]:
                a = e[node]
            if k > until and a == arr[k]:
                break
            arr[k] = a
            if a > close[node] + _EPS:
                ok = False
            t, q = a + s, p
        return ok

    def _backward(self, route: SearchRoute, start: int, until: int) -> None:
        """Latest arrivals from index ``start`` down (at least through ``until``)."""
        nodes, lat, T, place, close, s = route.nodes, route.lat, self.T, self.place, \
            self.close, self.s
        n = len(nodes)
        for k in range(min(start, n - 1), -1, -1):
            node = nodes[k]
            v = close[node]
            if k + 1 < n:
                nxt = lat[k + 1] - s - T[place[node]][place[nodes[k + 1]]]
                if nxt < v:
                    v = nxt
            if k < until and v == lat[k]:
                break
            lat[k] = v

    def _loads(self, route: SearchRoute, start: int, until: int) -> None:
        nodes, kg, cnt, w = route.nodes, route.kg, route.cnt, self.w
        load = kg[start - 1] if start > 0 else 0.0
        count = cnt[start - 1] if start > 0 else 0
        for k in range(start, min(until + 1, len(nodes))):
            node = nodes[k]
            if node % 2 == 0:
                load += w[node]
                count += 1
            else:
                load -= w[node]
                count -= 1
            kg[k] = load
            cnt[k] = count

    def _battery_ok(self, route: SearchRoute) -> bool:
        """The battery forecast after every stop stays above the reserve."""
        if self.to_charger is None or route.drain_per_s <= 0:
            return True
        budget = (route.battery - route.reserve) / route.drain_per_s
        worst = max(self.to_charger) if self.to_charger else 0.0
        if route.travel_s + len(route.nodes) * self.s + worst <= budget:
            return True
        T, place, s, tc = self.T, self.place, self.s, self.to_charger
        q, used = route.start_place, 0.0
        for node in route.nodes:
            p = place[node]
            used += T[q][p] + s
            if used + tc[p] > budget + _EPS:
                return False
            q = p
        return True

    # ------------------------------------------------------------------ moves

    def _remove(self, route: SearchRoute, job: int) -> tuple[int, int, float]:
        """Take job ``job`` out; returns its insertion positions and the travel saved."""
        nodes = route.nodes
        ip = nodes.index(2 * job)
        idl = nodes.index(2 * job + 1, ip + 1)
        before = self._leg_cost(route, ip) + self._leg_cost(route, idl, skip=ip)
        del nodes[idl], route.arr[idl], route.lat[idl], route.kg[idl], route.cnt[idl]
        del nodes[ip], route.arr[ip], route.lat[ip], route.kg[ip], route.cnt[ip]
        route.travel_s -= before
        self._loads(route, ip, idl - 2)
        self._forward(route, ip, idl - 2)
        self._backward(route, idl - 2, ip - 1)
        return ip, idl - 1, before

    def _leg_cost(self, route: SearchRoute, k: int, skip: int = -1) -> float:
        """Travel the node at ``k`` adds between its neighbours (``skip``: an index taken
        out first)."""
        nodes, T, place = route.nodes, self.T, self.place
        prev_k = k - 1
        if prev_k == skip:
            prev_k -= 1
        q0 = place[nodes[prev_k]] if prev_k >= 0 else route.start_place
        p = place[nodes[k]]
        if k + 1 < len(nodes):
            q1 = place[nodes[k + 1]]
            return T[q0][p] + T[p][q1] - T[q0][q1]
        return T[q0][p]

    def _insert(self, route: SearchRoute, job: int, a: int, b: int) -> bool:
        """Put job ``job``'s pickup before index ``a`` and its delivery before ``b``
        (``a <= b``, indices of the list without the job); False if a stop it re-timed
        misses its deadline (a guard: :meth:`best_insertion` checked it)."""
        nodes = route.nodes
        cost = self._insert_cost(route, job, a, b)
        for lst, value in ((route.arr, 0.0), (route.lat, 0.0), (route.kg, 0.0),
                           (route.cnt, 0)):
            lst.insert(b, value)
            lst.insert(a, value)
        nodes.insert(b, 2 * job + 1)
        nodes.insert(a, 2 * job)
        route.travel_s += cost
        self._loads(route, a, b + 1)
        ok = self._forward(route, a, b + 1)
        self._backward(route, b + 1, a)
        return ok

    def _insert_cost(self, route: SearchRoute, job: int, a: int, b: int) -> float:
        nodes, T, place = route.nodes, self.T, self.place
        qp, qd = place[2 * job], place[2 * job + 1]
        n = len(nodes)
        q0 = place[nodes[a - 1]] if a > 0 else route.start_place
        if a == b:
            if a < n:
                q1 = place[nodes[a]]
                return T[q0][qp] + T[qp][qd] + T[qd][q1] - T[q0][q1]
            return T[q0][qp] + T[qp][qd]
        cost = T[q0][qp] + T[qp][place[nodes[a]]] - T[q0][place[nodes[a]]]
        qm = place[nodes[b - 1]]
        if b < n:
            q1 = place[nodes[b]]
            return cost + T[qm][qd] + T[qd][q1] - T[qm][q1]
        return cost + T[qm][qd]

    def best_insertion(
        self, route: SearchRoute, job: int, bound: float
    ) -> tuple[float, int, int]:
        """The cheapest feasible ``(cost, a, b)`` below ``bound`` (``(inf, -1, -1)``)."""
        T, place, e, close, s = self.T, self.place, self.e, self.close, self.s
        nodes, arr, lat, kgs, cnt = route.nodes, route.arr, route.lat, route.kg, route.cnt
        P, D = 2 * job, 2 * job + 1
        qp, qd = place[P], place[D]
        ep, lp, ed, ld, pay = e[P], close[P], e[D], close[D], self.w[P]
        cap, slots = route.capacity_kg, route.slots
        if pay > cap + _EPS or slots < 1:
            return INF, -1, -1
        n = len(nodes)
        a_lo = bisect.bisect_left(arr, ep - self.reach_s)
        a_hi = min(n, bisect.bisect_right(arr, lp - s))
        Tp, Tpd = T[qp], T[qp][qd]
        best, best_a, best_b = bound, -1, -1
        steps = 0
        for a in range(a_lo, a_hi + 1):
            if a > 0:
                prev = nodes[a - 1]
                q0 = place[prev]
                t0 = arr[a - 1] + s
                load0, count0 = kgs[a - 1], cnt[a - 1]
            else:
                q0, t0, load0, count0 = route.start_place, route.start_s, 0.0, 0
            if load0 + pay > cap + _EPS or count0 + 1 > slots:
                continue
            T0 = T[q0]
            ap = t0 + T0[qp]
            if ap < ep:
                ap = ep
            if ap > lp + _EPS:
                break  # later positions only arrive later
            if a < n:
                qa = place[nodes[a]]
                base = T0[qp] + Tp[qa] - T0[qa]
            else:
                qa = -1
                base = T0[qp]
            if base >= best:
                continue
            steps += 1
            # The delivery right after the pickup.
            ad = ap + s + Tpd
            if ad < ed:
                ad = ed
            if ad <= ld + _EPS:
                if a < n:
                    cost = T0[qp] + Tpd + T[qd][qa] - T0[qa]
                    if cost < best:
                        na = ad + s + T[qd][qa]
                        if na < e[nodes[a]]:
                            na = e[nodes[a]]
                        if na <= lat[a] + _EPS:
                            best, best_a, best_b = cost, a, a
                else:
                    cost = T0[qp] + Tpd
                    if cost < best:
                        best, best_a, best_b = cost, a, a
            # The delivery after stop m >= a (the stops between are pushed later).
            t, q = ap, qp
            for m in range(a, n):
                node = nodes[m]
                qm = place[node]
                am = t + s + T[q][qm]
                if am < e[node]:
                    am = e[node]
                if am > lat[m] + _EPS or kgs[m] + pay > cap + _EPS or cnt[m] + 1 > slots:
                    break
                Tm = T[qm]
                ad = am + s + Tm[qd]
                if ad > ld + _EPS:
                    break
                steps += 1
                if m + 1 < n:
                    q1 = place[nodes[m + 1]]
                    cost = base + Tm[qd] + T[qd][q1] - Tm[q1]
                    if cost < best:
                        if ad < ed:
                            ad = ed
                        nx = ad + s + T[qd][q1]
                        if nx < e[nodes[m + 1]]:
                            nx = e[nodes[m + 1]]
                        if nx <= lat[m + 1] + _EPS:
                            best, best_a, best_b = cost, a, m + 1
                else:
                    cost = base + Tm[qd]
                    if cost < best:
                        best, best_a, best_b = cost, a, m + 1
                t, q = am, qm
        self.steps += steps
        if best_a < 0:
            return INF, -1, -1
        return best, best_a, best_b

    def run(self, *, budget: int, passes: int = 8, jobs: Sequence[int] | None = None
            ) -> SearchResult:
        """Relocate pairs until a pass saves nothing, ``passes`` ran or ``budget`` steps
        are spent; ``jobs`` (default: all, in index order) are the ones moved."""
        order = list(self.where) if jobs is None else list(jobs)
        moves, saved, done = 0, 0.0, 0
        moved: dict[int, tuple[int, int]] = {}
        touched: set[int] = set()
        home = dict(self.where)
        for _ in range(passes):
            if self.steps >= budget:
                break
            done += 1
            improved = False
            for job in order:
                if self.steps >= budget:
                    break
                r = self.where[job]
                route = self.routes[r]
                a0, b0, gain = self._remove(route, job)
                best, best_r, best_a, best_b = gain - 1e-3, r, a0, b0
                for rr, other in enumerate(self.routes):
                    cost, a, b = self.best_insertion(other, job, best)
                    if a >= 0 and cost < best:
                        best, best_r, best_a, best_b = cost, rr, a, b
                target = self.routes[best_r]
                ok = self._insert(target, job, best_a, best_b)
                if best_r == r and best_a == a0 and best_b == b0:
                    continue
                if not ok or not self._battery_ok(target):
                    self._remove(target, job)
                    self._insert(route, job, a0, b0)
                    continue
                self.where[job] = best_r
                touched.update((r, best_r))
                moves += 1
                saved += gain - best
                improved = True
                if best_r != home[job]:
                    moved[job] = (home[job], best_r)
                else:
                    moved.pop(job, None)
            if not improved:
                break
        return SearchResult(moves=moves, moved=moved, touched=frozenset(touched),
                            saved_s=saved, steps=self.steps, passes=done)

    def ruin_recreate(self, *, budget: int, rounds: int, size: int = 6, seed: int = 0,
                      jobs: Sequence[int] | None = None) -> SearchResult:
        """Take ``size`` related jobs out (near in time and place to a seed job drawn with
        a seeded generator) and put them back one by one where each adds the least
        travel; keep the result if it saves travel, else restore. ``rounds`` rounds or
        until ``budget`` steps are spent; deterministic for a given ``seed``."""
        order = sorted(self.where if jobs is None else jobs, key=lambda j: (self.e[2 * j], j))
        if len(order) < 2:
            return SearchResult(moves=0, moved={}, touched=frozenset(), saved_s=0.0,
                                steps=self.steps, passes=0)
        rng = random.Random(seed)
        T, place, e = self.T, self.place, self.e
        home = dict(self.where)
        touched: set[int] = set()
        moves, saved, done = 0, 0.0, 0
        size = min(size, len(order))
        for _ in range(rounds):
            if self.steps >= budget:
                break
            done += 1
            i = rng.randrange(len(order))
            seed_job = order[i]
            near = order[max(0, i - 3 * size): i + 3 * size + 1]
            ps, ds, ts = place[2 * seed_job], place[2 * seed_job + 1], e[2 * seed_job]
            near.sort(key=lambda j: (T[ps][place[2 * j]] + T[ds][place[2 * j + 1]]
                                     + 0.1 * abs(e[2 * j] - ts) + rng.random(), j))
            out = near[:size]
            before = sum(route.travel_s for route in self.routes)
            where = {j: self.where[j] for j in out}
            changed = set(where.values())
            taken: list[tuple[int, int, int, int]] = []  # (job, route, a, b) to undo
            for j in out:
                a0, b0, _ = self._remove(self.routes[self.where[j]], j)
                taken.append((j, self.where[j], a0, b0))
            ok = True
            out.sort(key=lambda j: (e[2 * j], j))
            placed: list[tuple[int, int]] = []
            for j in out:
                best, best_r, best_a, best_b = INF, -1, -1, -1
                first = where[j]  # its old robot first: a good bound early
                for rr in (first, *(r for r in range(len(self.routes)) if r != first)):
                    cost, a, b = self.best_insertion(self.routes[rr], j, best)
                    if a >= 0 and cost < best:
                        best, best_r, best_a, best_b = cost, rr, a, b
                if best_r < 0:
                    ok = False
                    break
                ok = self._insert(self.routes[best_r], j, best_a, best_b)
                placed.append((j, best_r))
                changed.add(best_r)
                if not ok:
                    break
            after = sum(route.travel_s for route in self.routes)
            if ok and after < before - 1e-3 and all(
                    self._battery_ok(self.routes[r]) for r in changed):
                for j, r in placed:
                    self.where[j] = r
                moves += 1
                saved += before - after
                touched |= changed
                continue
            for j, r in reversed(placed):  # undo, exactly, in reverse order
                self._remove(self.routes[r], j)
            for j, r, a0, b0 in reversed(taken):
                self._insert(self.routes[r], j, a0, b0)
        moved = {j: (home[j], r) for j, r in self.where.items() if r != home[j]}
        return SearchResult(moves=moves, moved=moved, touched=frozenset(touched),
                            saved_s=saved, steps=self.steps, passes=done)

    def improve(self, *, budget: int, rounds: int, size: int = 6, seed: int = 0,
                jobs: Sequence[int] | None = None) -> SearchResult:
        """Pair relocation to a local optimum, then ``rounds`` of ruin and recreate, then
        relocation again, all within ``budget`` steps."""
        home = dict(self.where)
        first = self.run(budget=budget, jobs=jobs)
        middle = self.ruin_recreate(budget=budget, rounds=rounds, size=size, seed=seed,
                                    jobs=jobs)
        last = self.run(budget=budget, jobs=jobs)
        moved = {j: (home[j], r) for j, r in self.where.items() if r != home[j]}
        parts = (first, middle, last)
        return SearchResult(
            moves=sum(p.moves for p in parts), moved=moved,
            touched=first.touched | middle.touched | last.touched,
            saved_s=sum(p.saved_s for p in parts), steps=self.steps,
            passes=sum(p.passes for p in parts))
