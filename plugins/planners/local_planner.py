"""``corridor``: the local planner — actions, codes and fuzzy state variables per corridor.

For each leg of a route (one corridor) the planner reads the corridor's geometry from the
spatial database and lists, with their positions along the corridor (metres from the
corridor start, the corridor's own frame):

- drive segments: ``drive_keep_right`` (autonomous fuzzy navigation), ``drive_centred``
  (through passage and fire doors, ``CENTRED_M`` either side), ``follow_line``
  (line-tracking: the last/first ``LINE_M`` at an elevator entry, the approach to a dock);
- ``open_door`` N before an automatic door (13, 15), carrying door N's code (and, in its
  parameters, where along the corridor the door itself is: ``centre_m``);
- ``call_elevator`` (with the call code of the stop) in front of the elevator door and
  ``select_floor`` (with the floor code) in the car;
- ``stop_at_door`` at the goal's office door, located by its door sign;
- ``dock`` at a charging station.

Codes travel only inside :attr:`Action.code` (a :class:`~executive.datatypes.Secret`);
:meth:`Action.public` leaves them out, and nothing here logs one. The effort is linear in
the number of objects (doors) in a corridor, as in the paper.

Fuzzy state variables (the paper: "a fuzzy state variable expresses a navigation advice
in a corridor", with a strength) are produced along each corridor: ``keep_right`` in open
corridor, ``centre`` at doors, ``slow`` approaching doors, elevators and the goal,
``stop_at`` the goal, ``turn_left``/``turn_right`` at the branch the route leaves by, and
``follow_line`` on line-tracking segments.
"""

from __future__ import annotations

from types import MappingProxyType
from typing import ClassVar

from executive.datatypes import (
    Action,
    ActionKind,
    Advice,
    FuzzyStateVariable,
    Route,
    RouteLeg,
)
from executive.hookspecs import hookimpl
from executive.interfaces import LocalPlanner
from executive.spatialdb.model import Building, Corridor, Place

CENTRED_M = 1.5  # drive centred this far either side of a passage door
LINE_M = 1.5  # line-tracking at an elevator entry and before a dock
OPEN_AHEAD_M = 2.5  # ask an automatic door to open this far before it
SLOW_AHEAD_M = 3.0  # start slowing this far before a door, elevator or goal

_PRIORITY = {ActionKind.FOLLOW_LINE: 2, ActionKind.DRIVE_CENTRED: 1,
             ActionKind.DRIVE_KEEP_RIGHT: 0}
_ADVICE = {ActionKind.FOLLOW_LINE: (Advice.FOLLOW_LINE, 1.0),
           ActionKind.DRIVE_CENTRED: (Advice.CENTRE, 0.9),
           ActionKind.DRIVE_KEEP_RIGHT: (Advice.KEEP_RIGHT, 0.7)}


class CorridorLocalPlanner(LocalPlanner):
    """Per corridor: drive segments, door and elevator actions with codes, fuzzy advice."""

    name: ClassVar[str] = "corridor"

    def actions(self, building: Building, route: Route, *, goal: Place | None = None) -> Route:
        """``route`` with ``actions`` and ``advice`` filled in from its legs.

        ``goal`` (the place the route ends at) adds the stop at its door (or the dock when
        it is a charging station).
        """
        actions: list[Action] = []
        advice: list[FuzzyStateVariable] = []
        legs = route.legs
        for i, leg in enumerate(legs):
            prev = legs[i - 1] if i > 0 else None
            nxt = legs[i + 1] if i + 1 < len(legs) else None
            corridor = building.corridor(leg.corridor)
            if leg.to_floor is not None:
                self._ride(corridor, leg, actions, advice)
            else:
                self._drive(building, corridor, leg, prev, nxt,
                            goal if nxt is None else None, actions, advice)
        return Route(
            corridors=route.corridors, floors=route.floors, doors=route.doors,
            elevator_rides=route.elevator_rides, length_m=route.length_m,
            estimated_s=route.estimated_s, actions=tuple(actions), legs=route.legs,
            advice=tuple(advice),
        )

    # ------------------------------------------------------------------ elevator

    def _ride(self, car: Corridor, leg: RouteLeg, actions: list[Action],
              advice: list[FuzzyStateVariable]) -> None:
        length = car.length_m
        actions.append(Action(car.number, 0.0, ActionKind.FOLLOW_LINE, until_m=length,
                              target="elevator car"))
        actions.append(Action(
            car.number, length, ActionKind.SELECT_FLOOR, target=f"floor {leg.to_floor}",
            code=car.code("floor", leg.to_stop if leg.to_stop is not None else 0),
            params=MappingProxyType({"floor": leg.to_floor, "stop": leg.to_stop})))
        actions.append(Action(car.number, length, ActionKind.FOLLOW_LINE, until_m=0.0,
                              target="out of the car"))
        advice.append(FuzzyStateVariable(Advice.FOLLOW_LINE, 1.0, at_m=0.0,
                                         corridor=car.number, until_m=length))

    # ------------------------------------------------------------------ corridors

    def _drive(
        self,
        building: Building,
        c: Corridor,
        leg: RouteLeg,
        prev: RouteLeg | None,
        nxt: RouteLeg | None,
        goal: Place | None,
        actions: list[Action],
        advice: list[FuzzyStateVariable],
    ) -> None:
        a, b = leg.from_m, leg.to_m
        sign = 1.0 if b >= a else -1.0
        lo, hi = min(a, b), max(a, b)
        zones: list[tuple[float, float, ActionKind]] = []
        events: list[tuple[float, Action]] = []
        hints: list[FuzzyStateVariable] = []
        for side, e in c.doors():
            if not e.is_passage_door:
                continue
            centre = e.centre_m
            if not lo - 1e-9 <= centre <= hi + 1e-9:
                continue
            zones.append((centre - CENTRED_M, centre + CENTRED_M, ActionKind.DRIVE_CENTRED))
            number = e.door_number
            at = _clip(centre - sign * OPEN_AHEAD_M, lo, hi)
            if e.is_automatic_door:
                events.append((at, Action(
                    c.number, at, ActionKind.OPEN_DOOR, target=f"door {number}",
                    code=c.code("door", number) if number is not None else None,
                    params=MappingProxyType({"door": number, "side": side,
                                             "centre_m": centre}))))
            else:
                events.append((at, Action(
                    c.number, at, ActionKind.OPEN_DOOR, target="manual door",
                    params=MappingProxyType({"door": number, "side": side, "manual": True,
                                             "centre_m": centre}))))
            hints.append(FuzzyStateVariable(Advice.SLOW, 0.6, at_m=_clip(
                centre - sign * SLOW_AHEAD_M, lo, hi), corridor=c.number, until_m=centre))
        if nxt is not None and nxt.to_floor is not None:
            # Entering an elevator: line-tracking to the car, call it first.
            start = _clip(b - sign * LINE_M, lo, hi)
            zones.append((min(start, b), max(start, b), ActionKind.FOLLOW_LINE))
            car = building.corridor(nxt.corridor)
            stop = nxt.from_stop if nxt.from_stop is not None else 0
            events.append((start, Action(
                c.number, start, ActionKind.CALL_ELEVATOR, target=car.name or str(car.number),
                code=car.code("call", stop),
                params=MappingProxyType({"elevator": car.number, "floor": nxt.floor,
                                         "to_floor": nxt.to_floor}))))
            hints.append(FuzzyStateVariable(Advice.SLOW, 0.8, at_m=_clip(
                b - sign * SLOW_AHEAD_M, lo, hi), corridor=c.number, until_m=b))
        if prev is not None and prev.to_floor is not None:
            end = _clip(a + sign * LINE_M, lo, hi)
            zones.append((min(a, end), max(a, end), ActionKind.FOLLOW_LINE))
        dock = goal is not None and goal.usage == "charger"
        if dock:
            start = _clip(b - sign * LINE_M, lo, hi)
            zones.append((min(start, b), max(start, b), ActionKind.FOLLOW_LINE))
        # Drive segments in travel order, the strongest mode winning where zones overlap.
        cuts = sorted({lo, hi, *(_clip(z0, lo, hi) for z0, _, _ in zones),
                       *(_clip(z1, lo, hi) for _, z1, _ in zones)})
        segments: list[tuple[float, float, ActionKind]] = []
        for x0, x1 in zip(cuts, cuts[1:], strict=False):
            if x1 - x0 < 1e-6:
                continue
            mid = 0.5 * (x0 + x1)
            kind = max((k for z0, z1, k in zones if z0 <= mid <= z1),
                       key=lambda k: _PRIORITY[k], default=ActionKind.DRIVE_KEEP_RIGHT)
            if segments and segments[-1][2] is kind and abs(segments[-1][1] - x0) < 1e-6:
                segments[-1] = (segments[-1][0], x1, kind)
            else:
                segments.append((x0, x1, kind))
        if sign < 0:
            segments = [(x1, x0, k) for x0, x1, k in reversed(segments)]
        if not segments:
            segments = [(a, b, ActionKind.DRIVE_KEEP_RIGHT)]
        for x0, x1, kind in segments:
            events.append((x0, Action(c.number, round(x0, 3), kind, until_m=round(x1, 3))))
            adv, strength = _ADVICE[kind]
            hints.append(FuzzyStateVariable(adv, strength, at_m=round(x0, 3),
                                            corridor=c.number, until_m=round(x1, 3)))
        if goal is not None:
            hints.append(FuzzyStateVariable(Advice.SLOW, 1.0, at_m=_clip(
                b - sign * SLOW_AHEAD_M, lo, hi), corridor=c.number, until_m=b))
            hints.append(FuzzyStateVariable(Advice.STOP_AT, 1.0, at_m=b, corridor=c.number))
            if dock:
                events.append((b, Action(c.number, b, ActionKind.DOCK, target="charger")))
            else:
                events.append((b, _stop_at(c, goal)))
        elif nxt is not None and leg.exit_branch is not None and nxt.to_floor is None:
            turn = _turn(c, leg.exit_branch, sign)
            if turn is not None:
                hints.append(FuzzyStateVariable(turn, 1.0, at_m=b, corridor=c.number))
        events.sort(key=lambda ev: sign * ev[0])
        actions.extend(action for _, action in events)
        hints.sort(key=lambda h: sign * (h.at_m or 0.0))
        advice.extend(hints)


def _clip(x: float, lo: float, hi: float) -> float:
    return min(max(x, lo), hi)


def _turn(c: Corridor, branch: int, sign: float) -> Advice | None:
    """Left or right at a side branch, given the direction of travel along ``c``."""
    if not 0 <= branch < len(c.branch_points):
        return None
    lateral = c.branch_points[branch][1]
    if abs(lateral) < 1e-6:
        return None  # the corridor's end: straight on
    left = (lateral > 0) == (sign > 0)
    return Advice.TURN_LEFT if left else Advice.TURN_RIGHT


def _stop_at(c: Corridor, goal: Place) -> Action:
    """Stop at the goal's door; the door sign (36-40) names the room to the navigator."""
    sign_at = None
    for side, e in c.elements():
        if e.is_door_sign and goal.office is not None and e.phone_ref == goal.office \
                and (goal.side is None or side == goal.side):
            sign_at = round(e.centre_m, 3)
            break
    params = {"side": goal.side, "sign_at_m": sign_at}
    if goal.person:
        params["person"] = goal.person
    return Action(c.number, round(goal.along_m, 3), ActionKind.STOP_AT_DOOR,
                  target=goal.office or goal.name, params=MappingProxyType(params))


@hookimpl
def register_local_planners() -> list[type[LocalPlanner]]:
    """The corridor local planner."""
    return [CorridorLocalPlanner]
