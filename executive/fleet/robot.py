"""``ariadne robot``: one robot of the fleet, speaking VDA 5050 over a message bus.

:class:`RobotProcess` is the VDA 5050 side of one :class:`~executive.agent.RobotAgent` (the
same agent in ``ariadne simulate``, ``ariadne robot --sim`` and ``ariadne robot --scanner``;
only its body differs):

* it connects with a last will (``connection`` CONNECTIONBROKEN, retained), announces
  ONLINE (again after every reconnection), publishes its factsheet (retained: it declares
  ``runMission``, see :mod:`executive.fleet.vdamission`) and subscribes to its ``order`` and
  ``instantActions`` topics; every incoming message is checked by the strict parser of
  :mod:`executive.fleet.vda5050` — a malformed or schema-invalid one is logged as
  ``message_dropped`` (topic and reason, never a value) and dropped;
* an order with a ``runMission`` action starts that mission run; a plain order from a
  third-party master control (nodes and edges with ``pick`` / ``drop``, ``startCharging``,
  or nothing) becomes a run of a library mission: ``deliver.yaml`` from the ``pick`` place
  to the ``drop`` place, ``recharge.yaml``, or ``go_to.yaml`` to the room nearest its last
  node (the order-following mission). The robot plans its own route from where it believes
  it is;
* the door and elevator codes it uses are the order's (:class:`~executive.fleet.devicebus.
  NetworkDeviceBus` with :class:`~executive.fleet.devicebus.OrderCodes`), when the robot
  runs on the network controllers;
* ``state`` (position from the robot's own estimate, ``positionInitialized`` false while
  layer III is lost, driving, battery, ``loads``, errors, action states, order progress,
  and the mission's node results in ``information``) goes out when something changed and
  at least every ``state_period_s`` (busy) / ``idle_state_s`` (idle) of the ``wall``
  clock, with ``visualization`` beside it;
* ``instantActions``: ``cancelOrder`` stops the run (its unfinished actions FAILED),
  ``startPause`` / ``stopPause`` hold and resume the executive, ``factsheetRequest``,
  ``stateRequest``, and Ariadne's ``avoid`` (blocked corridors and doors).

Bus callbacks only queue what they parsed; the agent runs in the thread that calls
:meth:`RobotProcess.cycle` (:meth:`RobotProcess.run_forever` on real hardware, the
simulation loop otherwise). On real hardware a scanner or drive failure (silent, garbage,
gone) stops the drive, fails the order, publishes a FATAL ``hardwareFailure`` state and
raises the :class:`~executive.errors.SensorError` out of :meth:`RobotProcess.cycle`.
"""

from __future__ import annotations

import dataclasses
import math
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import structlog

from executive.agent import AgentEvent, RobotAgent
from executive.datatypes import MotionCommand
from executive.errors import PlanningError, SensorError
from executive.fleet import vda5050, vdamission
from executive.fleet.bus import MessageBus
from executive.fleet.devicebus import NetworkDeviceBus, OrderCodes
from executive.missions.library import (
    DELIVERY_MISSION,
    GO_TO_MISSION,
    RECHARGE_MISSION,
    MissionRun,
)

if TYPE_CHECKING:
    from executive.spatialdb import Building

log = structlog.get_logger()

#: How near (m) the robot's estimate must come to an order node to count it as passed.
NODE_REACHED_M = 1.5
FINAL = ("FINISHED", "FAILED")


# --------------------------------------------------------------------------- order bookkeeping


@dataclass
class _OrderRun:
    """An order being run: its nodes, edges, action states, progress and mission run."""

    order: vda5050.Order
    states: dict[str, list[str]]  # action id -> [type, status]
    run: MissionRun | None = None
    mission: str | None = None  # the runMission action id
    pick: str | None = None
    drop: str | None = None
    node: int = -1  # index of the last node passed
    mission_end: int = -1  # index of the node the mission under way ends at
    done: bool = False
    results: dict[str, str] = field(default_factory=dict)  # action id -> resultDescription

    @property
    def base_end(self) -> int:
        """Index of the decision point (the last released node)."""
        return self.order.base_end

    @property
    def horizon(self) -> bool:
        """The order has unreleased nodes: the robot waits at the decision point."""
        return self.base_end < len(self.order.nodes) - 1

    def action_of(self, action_type: str, *, pending: bool = False
                  ) -> vda5050.OrderAction | None:
        """The first action of ``action_type`` on the base (``pending``: not yet final)."""
        for node in self.order.nodes[:self.base_end + 1]:
            for action in node.actions:
                if action.action_type == action_type and not (
                        pending and self.states[action.action_id][1] in FINAL):
                    return action
        return None

    def node_of(self, action_id: str) -> int:
        for i, node in enumerate(self.order.nodes):
            if any(a.action_id == action_id for a in node.actions):
                return i
        return len(self.order.nodes) - 1

    def pass_node(self, index: int) -> None:
        """Count nodes up to ``index`` passed (never past the base); their plain actions
        are then FINISHED."""
        index = min(index, self.base_end)
        while self.node < index:
            self.node += 1
            for action in self.order.nodes[self.node].actions:
                entry = self.states[action.action_id]
                if (action.action_id not in (self.pick, self.drop, self.mission)
                        and entry[1] not in FINAL):
                    entry[1] = "FINISHED"

    def fail_unfinished(self, why: str | None = None) -> None:
        for aid, entry in self.states.items():
            if entry[1] not in FINAL:
                entry[1] = "FAILED"
                if why:
                    self.results[aid] = why[:200]
        self.done = True


def _stitched(current: vda5050.Order, update: vda5050.Order) -> vda5050.Order:
    """``current`` continued by ``update`` at the decision point (VDA 5050 2.1, 6.6.2): the
    base so far, the stitching node as first sent, then the update's nodes and edges; the
    old horizon is dropped."""
    end = current.base_end
    stitch = current.nodes[end]
    edges = tuple(e for e in current.edges if e.sequence_id < stitch.sequence_id)
    return dataclasses.replace(update, nodes=current.nodes[:end + 1] + update.nodes[1:],
                               edges=edges + update.edges)


# --------------------------------------------------------------------------- the robot


class RobotProcess:
    """One robot of the fleet: see the module docstring.

    ``agent`` is the robot's :class:`~executive.agent.RobotAgent` (its body already built:
    simulated or real); ``devices`` the :class:`~executive.fleet.devicebus.NetworkDeviceBus`
    it uses for doors and elevators, when it uses the network controllers (it receives the
    order's codes). ``clock`` is the agent's clock; ``wall`` times the ``state`` reports
    (``state_period_s`` while busy, ``idle_state_s`` while idle; VDA 5050 asks for one at
    least every 30 s).
    """

    def __init__(
        self,
        *,
        serial: str,
        bus: MessageBus,
        agent: RobotAgent,
        clock: Any,
        manufacturer: str = vda5050.DEFAULT_MANUFACTURER,
        devices: NetworkDeviceBus | None = None,
        state_rate_hz: float = 2.0,
        idle_state_s: float | None = None,
        wall: Callable[[], float] = time.monotonic,
        header_clock: Callable[[], Any] | None = None,
        close: Callable[[], None] | None = None,
    ) -> None:
        if not 0.01 <= state_rate_hz <= 10.0:
            raise vda5050.MessageError(f"state rate {state_rate_hz} Hz is outside 0.01..10 Hz")
        self.serial = serial
        self.bus = bus
        self.agent = agent
        self.building: Building = agent.building
        self.clock = clock
        self.devices = devices
        self.header = vda5050.HeaderFactory(manufacturer=manufacturer, serial=serial,
                                            clock=header_clock)
        self.state_period_s = 1.0 / state_rate_hz
        self.idle_state_s = idle_state_s if idle_state_s is not None else self.state_period_s
        self.wall = wall
        self._close = close
        self.paused = False
        self.errors: list[dict[str, Any]] = []
        #: Why the last order (or update) was not taken; kept until one is (6.6.4).
        self._order_errors: list[dict[str, Any]] = []
        self.run: _OrderRun | None = None
        self._instant_states: list[dict[str, Any]] = []
        self._inbox: deque[tuple[str, Any, Any]] = deque()
        self._lock = threading.Lock()
        self._seen_orders: set[tuple[str, int]] = set()
        self._information: deque[dict[str, Any]] = deque(maxlen=vdamission.INFORMATION_KEPT)
        self._incidents: list[tuple[float, dict[str, Any]]] = []
        self._seq = 0
        self._next_report = -math.inf
        self._signature: tuple[Any, ...] | None = None
        self.cycles = 0
        self.reports = 0
        # buildings carry no version yet: every robot reports version 1 of each level
        self._maps = vda5050.level_maps(len(self.building.levels), "1")

    # ----------------------------------------------------------------- bus

    def topic(self, name: str) -> str:
        """This robot's VDA 5050 topic ``name``."""
        return self.header.topic(name)

    def connect(self) -> None:
        """Last will, connect, subscribe to order / instantActions, announce ONLINE and
        publish the factsheet."""
        broken = vda5050.build_connection(self.header, "CONNECTIONBROKEN")
        self.bus.set_will(self.topic("connection"), broken, retain=True)
        hooks = getattr(self.bus, "on_reconnect", None)
        if hooks is not None:
            hooks.append(self._announce)
        self.bus.connect()
        if self.devices is not None:
            self.devices.start()
        self.bus.subscribe(self.topic("order"), self._on_order)
        self.bus.subscribe(self.topic("instantActions"), self._on_instant)
        self._announce()
        log.info("robot_online", layer="fleet", robot=self.serial)

    def _announce(self) -> None:
        self.bus.publish(self.topic("factsheet"), vdamission.build_factsheet(self.header),
                         retain=True)
        self.bus.publish(self.topic("connection"),
                         vda5050.build_connection(self.header, "ONLINE"), retain=True)

    def disconnect(self) -> None:
        """Announce OFFLINE and close the bus cleanly."""
        self.bus.publish(self.topic("connection"),
                         vda5050.build_connection(self.header, "OFFLINE"), retain=True)
        self.bus.close()

    def close(self) -> None:
        """Release the hardware (stop the drive, close the ports); nothing in simulation."""
        if self._close is not None:
            self._close()

    def _on_order(self, topic: str, payload: dict[str, Any]) -> None:
        try:
            order = vda5050.parse_order(payload)
        except vda5050.MessageError as error:
            log.warning("message_dropped", layer="fleet", topic=topic, reason=str(error))
            with self._lock:  # reported in state until an order is accepted (6.6.4)
                self._inbox.append(("rejected", error, None))
            return
        with self._lock:
            self._inbox.append(("order", order, None))

    def _on_instant(self, topic: str, payload: dict[str, Any]) -> None:
        try:
            actions = vdamission.parse_instant(payload)
        except vda5050.MessageError as error:
            log.warning("message_dropped", layer="fleet", topic=topic, reason=str(error))
            return
        with self._lock:
            self._inbox.append(("instant", actions, None))

    # ----------------------------------------------------------------- orders

    def _apply_inbox(self) -> None:
        with self._lock:
            items = list(self._inbox)
            self._inbox.clear()
        for kind, value, _extra in items:
            if kind == "order":
                self._accept(value)
            elif kind == "rejected":
                self._reject(value.error_type, str(value), value.references)
            else:
                for action in value:
                    self._instant(action)

    def _reject(self, error_type: str, why: str, references: Any = ()) -> None:
        """Report an order that was not taken (VDA 5050 2.1, 6.6.4) until one is."""
        self._order_errors = [{"errorType": error_type, "errorLevel": "WARNING",
                               "errorDescription": why[:200],
                               "errorReferences": [{"referenceKey": k, "referenceValue": v}
                                                   for k, v in references]}]
        log.info("order_rejected", layer="fleet", robot=self.serial, error=error_type,
                 reason=why[:200])

    def _accept(self, order: vda5050.Order) -> None:
        """Take a new order or an update of the current one (VDA 5050 2.1, figure 8)."""
        run = self.run
        refs = [("orderId", order.order_id), ("orderUpdateId", str(order.order_update_id))]
        if run is not None and run.order.order_id == order.order_id:
            current = run.order.order_update_id
            if order.order_update_id < current:
                self._reject("orderUpdateError", f"orderUpdateId {order.order_update_id} is "
                             f"lower than the current {current}", refs)
            elif order.order_update_id == current:
                log.info("order_repeated", layer="fleet", robot=self.serial,
                         order=order.order_id)
            else:
                self._update(run, order, refs)
            return
        self._speak(order.version)
        key = (order.order_id, order.order_update_id)
        if key in self._seen_orders:
            log.info("order_repeated", layer="fleet", robot=self.serial, order=order.order_id)
            return
        self._seen_orders.add(key)
        if self.run is not None and not self.run.done:
            self._abandon("replaced by a new order")
        states = {a.action_id: [a.action_type, "WAITING"]
                  for n in order.nodes for a in n.actions}
        run = _OrderRun(order, states)
        self.run = run
        self.errors = []
        self._order_errors = []
        self._start_mission(run)
        log.info("order_accepted", layer="fleet", robot=self.serial, order=order.order_id,
                 nodes=len(order.nodes), base=run.base_end + 1,
                 mission=run.run.mission if run.run else None,
                 coded=len(self.devices.codes) if self.devices is not None else 0)

    def _speak(self, version: str) -> None:
        """Answer in the version of the master whose order was taken (2.0.x or 2.1)."""
        answer = vda5050.answer_version(version)
        if answer != self.header.version:
            self.header.version = answer
            log.info("protocol_version", layer="fleet", robot=self.serial, version=answer,
                     master=version[:16])

    def _update(self, run: _OrderRun, update: vda5050.Order, refs: Any) -> None:
        """Stitch ``update`` onto ``run`` at its decision point, or reject it."""
        stitch = run.order.nodes[run.base_end]
        first = update.nodes[0]
        if (first.node_id, first.sequence_id) != (stitch.node_id, stitch.sequence_id):
            self._reject("orderUpdateError", f"the update starts at {first.node_id!r} "
                         f"(sequenceId {first.sequence_id}), not at the decision point "
                         f"{stitch.node_id!r} (sequenceId {stitch.sequence_id})", refs)
            return
        horizon = {a.action_id for n in run.order.nodes[run.base_end + 1:] for a in n.actions}
        for aid in horizon:
            run.states.pop(aid, None)
        run.order = _stitched(run.order, update)
        for node in update.nodes[1:]:
            for action in node.actions:
                run.states.setdefault(action.action_id, [action.action_type, "WAITING"])
        self._order_errors = []
        log.info("order_updated", layer="fleet", robot=self.serial, order=update.order_id,
                 update=update.order_update_id, nodes=len(run.order.nodes),
                 base=run.base_end + 1)
        if run.mission is not None:
            return  # a runMission order: the mission goes on as it was sent
        following = run.run is not None and run.run.mission == GO_TO_MISSION
        if self.agent.busy and not following:
            return  # a pick, drop or charge under way: it goes on; the new base after it
        run.done = False
        self._start_mission(run)

    def _start_mission(self, run: _OrderRun) -> None:
        """Start the mission of ``run``'s base (see :meth:`_mission_run`)."""
        try:
            mission_run, codes = self._mission_run(run)
        except (PlanningError, vda5050.MessageError) as error:
            self._fail(f"order not runnable: {error}")
            return
        run.run = mission_run
        run.mission_end = run.base_end
        if run.mission is None and (run.drop or run.pick):
            run.mission_end = run.node_of(run.drop or run.pick or "")
        if self.devices is not None:
            self.devices.codes = OrderCodes(run.order, codes=codes)
        self.agent.start(mission_run, self.clock.now_s())
        for aid in (run.mission, run.pick or run.drop):
            if aid is not None:
                run.states[aid][1] = "RUNNING"
        if run.mission is not None:
            run.pass_node(run.node_of(run.mission))
        self._handle(self.agent.drain())

    def _mission_run(self, run: _OrderRun) -> tuple[MissionRun, tuple[Any, ...]]:
        """The mission run an order asks for: its ``runMission`` action, or the
        order-following mission of a plain order (see the module docstring)."""
        action = run.action_of(vdamission.RUN_MISSION)
        order_id = run.order.order_id
        if run.order.order_update_id:  # each update's mission is a run of its own
            order_id = f"{order_id}.{run.order.order_update_id}"
        if action is not None:
            parsed = vdamission.parse_run_action(action)
            run.mission = action.action_id
            return (MissionRun(run_id=parsed.run, mission=parsed.mission,
                               parameters=parsed.parameters, job=parsed.job,
                               digest=parsed.digest), parsed.codes)
        pick, drop = run.action_of("pick", pending=True), run.action_of("drop", pending=True)
        charge = run.action_of("startCharging", pending=True)
        run.pick = pick.action_id if pick else None
        run.drop = drop.action_id if drop else None
        job = None
        for a in (pick, drop):
            if a is not None and isinstance(a.parameters.get("job"), str):
                job = a.parameters["job"]
        if drop is not None:
            delivery = self._place(run, drop)
            pickup = self._place(run, pick) if pick is not None else delivery
            return MissionRun(order_id, DELIVERY_MISSION, {"pickup": pickup,
                                                           "delivery": delivery},
                              job=job or run.order.order_id), ()
        if pick is not None:
            raise PlanningError(f"action {pick.action_id}: a pick without a drop")
        if charge is not None:
            run.drop = charge.action_id
            return MissionRun(order_id, RECHARGE_MISSION, {"min_fraction": 1.0}), ()
        last = run.order.nodes[run.base_end]  # the decision point: never into the horizon
        name = _nearest_room(self.building, last.x_m, last.y_m, last.floor)
        if name is None:
            raise PlanningError("no room near the order's decision point")
        return MissionRun(order_id, GO_TO_MISSION, {"place": name}), ()

    def _place(self, run: _OrderRun, action: vda5050.OrderAction) -> str:
        """Where ``action`` happens: Ariadne's ``place`` parameter, else (a standard
        ``pick`` / ``drop`` with only ``loadType`` and the like) the room nearest its node."""
        name = action.parameters.get("place")
        if name is None:
            node = run.order.nodes[run.node_of(action.action_id)]
            name = _nearest_room(self.building, node.x_m, node.y_m, node.floor)
            if name is None:
                raise PlanningError(f"action {action.action_id}: no room near its node")
        if not isinstance(name, str):
            raise PlanningError(f"action {action.action_id}: the place must be a string")
        self.building.find_place(name)  # PlanningError when unknown
        return name

    def _instant(self, action: vda5050.OrderAction) -> None:
        status, kind = "FINISHED", action.action_type
        if kind == "cancelOrder":
            if self.run is not None and not self.run.done:
                self._abandon("cancelled")
                log.info("order_cancelled", layer="fleet", robot=self.serial,
                         order=self.run.order.order_id)
            else:
                status = "FAILED"  # VDA 5050: nothing to cancel
        elif kind == "startPause":
            self.paused = True
            self.agent.body.send(MotionCommand(0.0, 0.0))
        elif kind == "stopPause":
            self.paused = False
        elif kind == "factsheetRequest":
            self.bus.publish(self.topic("factsheet"), vdamission.build_factsheet(self.header),
                             retain=True)
        elif kind == "stateRequest":
            self._next_report = -math.inf
        elif kind == vdamission.AVOID:
            try:
                corridors, doors, for_s = vdamission.parse_avoid(action.parameters)
            except vda5050.MessageError as error:
                log.warning("message_dropped", layer="fleet", topic=self.topic("instantActions"),
                            reason=str(error))
                status = "FAILED"
            else:
                until = self.clock.now_s() + for_s
                for c in corridors:
                    self.agent.blockages.block_corridor(c, until)
                for d in doors:
                    self.agent.blockages.block_door(d, until)
        else:
            status = "FAILED"  # an action this robot does not know
        self._instant_states.append({"actionId": action.action_id, "actionType": kind,
                                     "actionStatus": status})
        self._instant_states = self._instant_states[-10:]
        log.info("instant_action", layer="fleet", robot=self.serial, action=kind,
                 status=status)

    def _abandon(self, why: str) -> None:
        run = self.run
        if run is None:
            return
        if self.agent.busy:
            self.agent.abort(why, self.clock.now_s())
            self.agent.drain()
        run.fail_unfinished(why)

    def _fail(self, reason: str) -> None:
        run = self.run
        if run is not None:
            run.fail_unfinished(reason)
        self.errors = [{"errorType": "orderFailed", "errorLevel": "WARNING",
                        "errorDescription": reason[:200],
                        "errorReferences": [{"referenceKey": "orderId",
                                             "referenceValue": run.order.order_id}]
                        if run is not None else []}]
        log.info("order_failed", layer="fleet", robot=self.serial,
                 order=run.order.order_id if run else None, reason=reason[:200])

    # ----------------------------------------------------------------- the cycle

    @property
    def busy(self) -> bool:
        """An order is being run."""
        return self.run is not None and not self.run.done

    def cycle(self) -> None:
        """One cycle: apply what came in, run the agent, report what changed.

        On hardware the agent's step waits for the next front scan (the scanner paces it);
        a scanner or drive failure is raised after the FATAL state went out.
        """
        try:
            self._apply_inbox()
            if self.devices is not None:
                self.devices.poll()
            now = self.clock.now_s()
            if self.paused:
                self.agent.sense_idle(now)
                self.agent.body.send(MotionCommand(0.0, 0.0))
            else:
                busy = self.agent.busy
                self._handle(self.agent.step(now))
                if busy:
                    self.cycles += 1
        except SensorError as error:
            self._hardware_failed(error)
            raise
        self._progress()
        self.report_if_due()

    def report_if_due(self) -> None:
        """Publish ``state`` when something changed or its period is up."""
        now = self.wall()
        signature = self._state_signature()
        if signature != self._signature or now >= self._next_report:
            self.publish_state()
            self._signature = signature
            self._next_report = now + (self.state_period_s if self.busy or self.agent.busy
                                       else self.idle_state_s)

    def _state_signature(self) -> tuple[Any, ...]:
        run = self.run
        state = self.agent.state
        return (run.order.order_id if run else None,
                tuple(e[1] for e in run.states.values()) if run else (), run.node if run else -1,
                state.payload, state.payload_count, state.lost, self.paused,
                self.agent.body.charging, len(self.errors), self._seq, len(self._incidents),
                len(self._order_errors), run.order.order_update_id if run else 0,
                len(self._instant_states), self.agent.alive)

    def _hardware_failed(self, error: SensorError) -> None:
        """Safe state: fail the order, emergency-stop the drive, report FATAL."""
        log.error("hardware_failed", layer="fleet", robot=self.serial, reason=str(error))
        self.agent.body.halt()  # first: nothing may move while the order is wound up
        if self.run is not None and not self.run.done:
            try:
                self._abandon("hardware failed")
            except SensorError as second:  # the drive failed too while stopping
                log.error("hardware_failed", layer="fleet", robot=self.serial,
                          reason=str(second))
                self.run.fail_unfinished("hardware failed")
        self.agent.drain()
        self.errors = [{"errorType": "hardwareFailure", "errorLevel": "FATAL",
                        "errorDescription": str(error)[:200]}]
        if getattr(self.bus, "connected", False):
            self.publish_state()

    def _handle(self, events: list[AgentEvent]) -> None:
        for event in events:
            self._on_agent_event(event)

    def _on_agent_event(self, event: AgentEvent) -> None:
        run = self.run
        now = self.clock.now_s()
        if event.kind == "node":
            data = event.data
            self._info("missionNode", f"{data['path']}: {data['status']}"
                       + (f" ({data['reason']})" if data.get("reason") else ""),
                       run=event.run, node=data["path"], status=data["status"],
                       reason=data.get("reason") or None, started_s=data["started_s"],
                       ended_s=data["ended_s"])
            return
        if event.kind == "mission_event":
            data = event.data
            kind = str(data.get("kind"))
            refs = {k: v for k, v in data.items() if k not in ("kind", "message")}
            self._info("missionEvent", str(data.get("message", "")), run=event.run,
                       kind=kind, t_s=round(event.at_s, 3), **refs)
            if kind == "incident":
                self._incidents.append((now, vdamission.incident_error(
                    str(data.get("message", "incident")), incident=self._seq, run=event.run,
                    door=data.get("door"), elevator=data.get("elevator"),
                    t_s=round(event.at_s, 3))))
            if run is not None and not run.done:
                if kind == "pickup" and run.pick is not None:
                    run.states[run.pick][1] = "FINISHED"
                    run.pass_node(run.node_of(run.pick))
                    if run.drop is not None:
                        run.states[run.drop][1] = "RUNNING"
                elif kind == "delivery" and run.drop is not None:
                    run.states[run.drop][1] = "FINISHED"
            return
        if run is None or run.done:
            if event.kind == "dead":
                self.errors = [{"errorType": "robotDead", "errorLevel": "FATAL",
                                "errorDescription": str(event.reason)}]
            return
        if event.kind == "run_finished":
            if run.run is not None and event.run != run.run.run_id:
                return  # a run replaced by the mission of an order update
            status = event.data.get("status")
            reason = str(event.data.get("reason") or "mission failed")
            if status == "success":
                for aid in (run.pick, run.drop, run.mission):
                    if aid is not None and run.states[aid][1] not in FINAL:
                        run.states[aid][1] = "FINISHED"
                run.pass_node(run.mission_end)
                if run.mission_end < run.base_end:  # the base grew while it ran
                    self._start_mission(run)
                    return
                if run.horizon:  # at the decision point: wait for the base to grow
                    log.info("order_base_done", layer="fleet", robot=self.serial,
                             order=run.order.order_id)
                    return
                run.done = True
                log.info("order_finished", layer="fleet", robot=self.serial,
                         order=run.order.order_id)
            else:
                self._fail(reason)
        elif event.kind == "dead":
            run.fail_unfinished(str(event.reason))
            self.errors = [{"errorType": "robotDead", "errorLevel": "FATAL",
                            "errorDescription": str(event.reason)}]

    def _info(self, info_type: str, description: str, **refs: Any) -> None:
        self._seq += 1
        self._information.append(vdamission.information(info_type, description,
                                                        seq=self._seq, **refs))

    def _progress(self) -> None:
        """Count order nodes the robot's estimate has come near as passed."""
        run = self.run
        if run is None or run.done or run.mission is not None:
            return
        state = self.agent.state
        pose = state.pose
        stop = run.base_end  # never into the horizon
        for aid in (run.pick, run.drop):  # never past a pick or drop not yet done
            if aid is not None and run.states[aid][1] not in FINAL:
                stop = min(stop, run.node_of(aid))
                break
        for i in range(stop, run.node, -1):
            node = run.order.nodes[i]
            reach = (node.allowed_deviation_xy_m if node.allowed_deviation_xy_m is not None
                     else NODE_REACHED_M)
            if (node.floor in (None, pose.floor)
                    and math.hypot(node.x_m - pose.x_m, node.y_m - pose.y_m) <= reach):
                run.pass_node(i)
                break

    # ----------------------------------------------------------------- reports

    def report(self) -> vda5050.RobotStateReport:
        """The state to publish now (position: the robot's own estimate)."""
        agent = self.agent
        state = agent.state
        body = agent.body
        run = self.run
        driving = bool(body.moving) and not self.paused
        node_states: list[dict[str, Any]] = []
        edge_states: list[dict[str, Any]] = []
        actions: list[dict[str, Any]] = []
        last_id, last_seq = "", 0
        if run is not None:
            if run.node >= 0:
                last = run.order.nodes[run.node]
                last_id, last_seq = last.node_id, last.sequence_id
            if not run.done:
                node_states = vda5050.node_states(run.order.nodes[run.node + 1:])
                edge_states = [{"edgeId": e.edge_id, "sequenceId": e.sequence_id,
                                "released": e.released}
                               for e in run.order.edges if e.sequence_id > last_seq]
            actions = vda5050.action_states(run.states)
            for entry in actions:
                if entry["actionId"] in run.results:
                    entry["resultDescription"] = run.results[entry["actionId"]]
        now = self.clock.now_s()
        self._incidents = [(t, e) for t, e in self._incidents
                           if now - t < vdamission.INCIDENT_HOLD_S]
        information = list(self._information)
        running = agent.running_node()
        if running is not None:
            information.append(vdamission.information("missionRunning", running,
                                                       run=agent.run.run_id
                                                       if agent.run else None))
        owner = agent.load_owner
        loads = ([{"loadId": str(owner or ""), "loadType": str(state.payload)}]
                 if state.payload is not None else [])
        return vda5050.RobotStateReport(
            order_id=run.order.order_id if run else "",
            order_update_id=run.order.order_update_id if run else 0,
            last_node_id=last_id, last_node_sequence_id=last_seq, driving=driving,
            paused=self.paused, x_m=state.pose.x_m, y_m=state.pose.y_m,
            yaw_rad=state.pose.yaw_rad, floor=state.pose.floor,
            battery_charge=max(0.0, min(100.0, 100.0 * float(body.battery))),
            charging=bool(body.charging), node_states=node_states, edge_states=edge_states,
            action_states=actions + list(self._instant_states),
            errors=self._order_errors + self.errors + [e for _, e in self._incidents],
            velocity_mps=0.0, position_initialized=not state.lost, loads=loads,
            information=information,
            maps=self._maps if self.header.version == vda5050.VERSION else [])

    def publish_state(self) -> dict[str, Any]:
        """Publish (and return) ``state``; ``visualization`` goes out with it."""
        report = self.report()
        message = vda5050.build_state(self.header, report)
        self.bus.publish(self.topic("state"), message)
        self.bus.publish(self.topic("visualization"),
                         vda5050.build_visualization(self.header, report))
        self.reports += 1
        return message

    def run_forever(self, stop: threading.Event | None = None,
                    between: Callable[[], None] | None = None) -> None:
        """Connect, then cycle and report until ``stop`` is set (or interrupted).
        ``between`` runs after each cycle (the simulated world's step)."""
        stop = stop or threading.Event()
        self.connect()
        try:
            while not stop.is_set():
                self.cycle()
                if between is not None:
                    between()
        finally:
            log.info("robot_stopping", layer="fleet", robot=self.serial, cycles=self.cycles)


def _nearest_room(building: Building, x_m: float, y_m: float, floor: int | None
                  ) -> str | None:
    best, best_d = None, math.inf
    for designator in sorted(building.offices_by_designator):
        try:
            place = building.find_place(designator)
        except PlanningError:
            continue
        if floor is not None and place.floor != floor:
            continue
        corridor = building.corridor(place.corridor)
        # at its door: of two rooms facing each other, the one on the node's side
        lateral = {"L": 1.0, "R": -1.0}.get(place.side or "", 0.0) * corridor.width_m / 2
        x, y = corridor.to_global(place.along_m, lateral)
        d = math.hypot(x - x_m, y - y_m)
        if d < best_d:
            best, best_d = designator, d
    return best
