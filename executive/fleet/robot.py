"""``ariadne robot``: the executive on one robot, speaking VDA 5050 over a message bus.

:class:`RobotProcess` is one robot of the fleet:

* it connects with a last will (``connection`` CONNECTIONBROKEN, retained), announces
  ONLINE (again after every reconnection), and subscribes to its ``order`` and
  ``instantActions`` topics; every incoming message is checked by the strict parser of
  :mod:`executive.fleet.vda5050` — a malformed or schema-invalid one is logged as
  ``message_dropped`` (topic and reason, never a value) and dropped;
* an ``order`` becomes a mission tree for its :class:`~executive.cycle.Executive`, built from
  the registered behaviours: ``go_to`` the ``pick`` place, ``pickup``, ``go_to`` the ``drop``
  place, ``deliver`` (a ``startCharging`` action: ``dock``, ``charge``, ``undock``; an order
  without any of these: ``go_to`` the room nearest its last node). The robot plans its own
  route with the route and local planners, from where it believes it is;
* the door and elevator codes it uses are the ones of the order (the ``code`` parameter of
  its ``openDoor`` / ``callElevator`` / ``selectFloor`` actions): :class:`NetworkDeviceBus`
  is the executive's :class:`~executive.context.DeviceBus` on the network controllers of
  :mod:`plugins.devices.mqtt_door` / :mod:`plugins.devices.mqtt_elevator` and substitutes
  the order's code for whatever the behaviour passes. Without a code in the order the
  request goes out without one and the controller refuses it;
* ``--sim``: the robot lives in its own simulated building (:mod:`executive.simulation.world`,
  one robot, its two ``simulated_laser`` scanners at the true pose, the ``sim_diff_drive``
  base). The network controllers decide; the simulated door leaves and elevator car are
  their physical twins, moved only once the controller on the bus has answered ``open`` /
  ``arrived``. The executive cycle runs every 1/16 s of a :class:`~executive.simclock.SimClock`
  paced at ``speed`` simulated seconds per wall second;
* real hardware (``scanner=PORT``): the agent is a
  :class:`~executive.fleet.hardware.HardwareAgent` (see :mod:`executive.fleet.hardware`:
  the same executive and mission trees on the ``sick_lms`` scanners and a real drive
  plugin, configured by a :class:`~executive.fleet.hardware.HardwareConfig`; no simulated
  object is built). A cycle runs per front scan and time is the wall clock. A scanner or
  drive failure (silent, garbage, gone) stops the drive, fails the order, publishes a
  FATAL ``hardwareFailure`` state and raises the :class:`~executive.errors.SensorError`
  out of :meth:`RobotProcess.step`;
* ``state`` (position from the robot's own estimate, driving, battery, errors, action
  states, order progress: ``lastNodeId`` / ``lastNodeSequenceId``, ``nodeStates`` /
  ``edgeStates``) and ``visualization`` go out at ``state_rate_hz`` of the wall clock;
* ``instantActions``: ``cancelOrder`` stops the mission (its unfinished actions FAILED),
  ``startPause`` / ``stopPause`` hold and resume the executive.

Bus callbacks only queue what they parsed; the executive, the world and the reports run in
the thread of :meth:`RobotProcess.run_forever` (or of the caller of :meth:`RobotProcess.step`).
"""

from __future__ import annotations

import math
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import UTC, datetime
from typing import TYPE_CHECKING, Any

import structlog

from executive.context import ChargerState, DoorState, ElevatorState
from executive.datatypes import MotionCommand, Secret
from executive.errors import PlanningError, SensorError, UserError
from executive.fleet import vda5050
from executive.fleet.bus import MessageBus
from executive.fleet.hardware import HardwareConfig, open_hardware_agent
from executive.fleet.vdarobot import DEVICE_PREFIX, device_topic
from executive.simulation.agents import ExecutiveAgent

if TYPE_CHECKING:
    from executive.spatialdb import Building

log = structlog.get_logger()

CYCLE_S = 1.0 / 16.0
#: How near (m) the robot's estimate must come to an order node to count it as passed.
NODE_REACHED_M = 1.5
FINAL = ("FINISHED", "FAILED")


# --------------------------------------------------------------------------- codes


class OrderCodes:
    """The door and elevator codes of one order, keyed by what they open.

    ``("door", n)``; ``("call", elevator, level)`` for a call from a level;
    ``("floor", elevator, stop)`` for a floor selected inside the car. Values are
    :class:`~executive.datatypes.Secret` s; nothing here prints them.
    """

    def __init__(self, order: vda5050.Order | None = None) -> None:
        self._codes: dict[tuple[Any, ...], Secret] = {}
        if order is None:
            return
        for node in order.nodes:
            for action in node.actions:
                if action.code is None:
                    continue
                p = action.parameters
                key: tuple[Any, ...] | None = None
                if action.action_type == "openDoor" and isinstance(p.get("door"), int):
                    key = ("door", p["door"])
                elif action.action_type == "callElevator" and isinstance(p.get("elevator"), int):
                    key = ("call", p["elevator"], p.get("floor"))
                elif action.action_type == "selectFloor" and isinstance(p.get("elevator"), int):
                    key = ("floor", p["elevator"], p.get("stop"))
                if key is not None:
                    self._codes[key] = action.code

    def __len__(self) -> int:
        return len(self._codes)

    def door(self, number: int) -> Secret | None:
        """The code of door ``number`` in the order, if any."""
        return self._codes.get(("door", number))

    def call(self, elevator: int, level: int) -> Secret | None:
        """The code to call ``elevator`` on ``level``."""
        return self._codes.get(("call", elevator, level))

    def floor(self, elevator: int, stop: int) -> Secret | None:
        """The code to select ``stop`` inside ``elevator``."""
        return self._codes.get(("floor", elevator, stop))


# --------------------------------------------------------------------------- device bus


@dataclass
class _Request:
    kind: str  # "door", "call", "floor"
    number: int
    stop: int
    code: Secret | None = field(repr=False)
    reply: str | None = None
    forwarded: bool = False


class NetworkDeviceBus:
    """The executive's ``DeviceBus`` on the MQTT door and elevator controllers.

    Requests go to ``ariadne/v1/devices/<kind>/<n>/command`` with the code from the order
    (:attr:`codes`); the controllers' ``state`` replies decide. ``local`` (the simulated
    building's own ``DeviceBus``) is the physical twin: a request is passed on to it once its
    controller answered ``open`` / ``arrived``, and door and car states are then read from
    it. Without ``local`` (real hardware) the states are the controllers' replies. A refused
    request reads as a jammed door or a stuck car, so the behaviour fails with an incident.

    Replies arrive in the bus thread and are only recorded; :meth:`poll` (called by the robot
    every cycle and after each request, in its own thread) passes granted requests on to
    ``local``. Every method must be called from that one thread.
    """

    def __init__(self, *, bus: MessageBus, serial: str, building: Building,
                 local: Any | None = None) -> None:
        self.bus = bus
        self.serial = serial
        self.building = building
        self.local = local
        self.codes = OrderCodes()
        self._lock = threading.Lock()
        self._doors: dict[int, _Request] = {}
        self._cars: dict[int, _Request] = {}
        self._door_state: dict[int, str] = {}
        self._car_state: dict[int, tuple[str, int]] = {}
        self.sent: list[tuple[str, int]] = []  # (kind, number): never the codes

    def start(self) -> None:
        """Subscribe to every device's ``state`` topic."""
        self.bus.subscribe(f"{DEVICE_PREFIX}/+/+/state", self._on_state)

    # ----------------------------------------------------------------- replies

    def _on_state(self, topic: str, payload: dict[str, Any]) -> None:
        parts = topic.split("/")
        state, robot = payload.get("state"), payload.get("robot")
        if len(parts) != 6 or not parts[4].isdigit() or not isinstance(state, str):
            log.warning("message_dropped", layer="fleet", topic=topic, reason="not a device state")
            return
        kind, number = parts[3], int(parts[4])
        with self._lock:
            if kind == "door":
                self._door_state[number] = state
                request = self._doors.get(number)
                if request is not None and (state == "open" or (
                        state == "refused" and robot in (None, self.serial))):
                    request.reply = state
            elif kind == "elevator":
                stop = payload.get("stop")
                stop = stop if isinstance(stop, int) else -1
                self._car_state[number] = (state, stop)
                request = self._cars.get(number)
                if request is not None and stop == request.stop and state in (
                        "arrived", "refused"):
                    request.reply = state

    def poll(self) -> None:
        """Pass requests their controller has granted on to the physical twin."""
        if self.local is None:
            return
        with self._lock:
            granted = [r for r in (*self._doors.values(), *self._cars.values())
                       if r.reply in ("open", "arrived") and not r.forwarded]
            for request in granted:
                request.forwarded = True
        for r in granted:
            if r.kind == "door":
                self.local.request_door_open(r.number, r.code)
            elif r.kind == "call":
                self.local.call_elevator(r.number, r.stop, r.code)
            else:
                self.local.select_floor(r.number, r.stop, r.code)

    # ----------------------------------------------------------------- requests

    def _send(self, kind: str, number: int, payload: dict[str, Any],
              code: Secret | None) -> None:
        message = {**payload, "robot": self.serial}
        if code is not None:
            message["code"] = code.reveal()
        self.sent.append((kind, number))
        self.bus.publish(device_topic(kind, number, "command"), message)
        self.poll()  # a reply that came at once (in-process bus) reaches the twin now

    def _level(self, elevator: int, stop: int) -> int | None:
        try:
            levels = self.building.stop_levels(self.building.corridor(elevator))
        except (KeyError, PlanningError, ValueError, IndexError):
            return None
        return int(levels[stop]) if 0 <= stop < len(levels) else None

    def request_door_open(self, number: int, code: Secret | None) -> None:
        """Ask door ``number`` to open with the order's code (``code`` is not used)."""
        secret = self.codes.door(number)
        with self._lock:
            self._doors[number] = _Request("door", number, 0, secret)
        self._send("door", number, {"command": "open"}, secret)

    def door_state(self, number: int) -> DoorState:
        """``open`` once the controller opened it (and the twin's leaf is open)."""
        with self._lock:
            request = self._doors.get(number)
            reply = request.reply if request is not None else None
            network = self._door_state.get(number)
        if reply == "refused":
            return "jammed"
        if self.local is not None:
            if request is None or reply == "open":
                return self.local.door_state(number)  # type: ignore[no-any-return]
            return "closed"
        if network == "open":
            return "open"
        return "closed" if network in ("closed", "refused") else "unknown"

    def call_elevator(self, elevator: int, stop: int, code: Secret | None) -> None:
        """Call ``elevator`` to ``stop`` with the order's call code for that level."""
        level = self._level(elevator, stop)
        secret = self.codes.call(elevator, level) if level is not None else None
        with self._lock:
            self._cars[elevator] = _Request("call", elevator, stop, secret)
        self._send("elevator", elevator, {"command": "call", "floor": level, "stop": stop},
                   secret)

    def select_floor(self, elevator: int, stop: int, code: Secret | None) -> None:
        """Select ``stop`` inside ``elevator`` with the order's floor code."""
        secret = self.codes.floor(elevator, stop)
        with self._lock:
            self._cars[elevator] = _Request("floor", elevator, stop, secret)
        self._send("elevator", elevator, {"command": "select", "stop": stop,
                                          "floor": self._level(elevator, stop)}, secret)

    def elevator_state(self, elevator: int) -> ElevatorState:
        """Where the car is: the twin's state once granted; refused reads as stuck."""
        with self._lock:
            request = self._cars.get(elevator)
            reply = request.reply if request is not None else None
            network = self._car_state.get(elevator)
        if reply == "refused":
            return ElevatorState(request.stop if request else 0, False, "stuck")
        if self.local is not None:
            state = self.local.elevator_state(elevator)
            if request is not None and reply is None:  # not granted yet: the car waits
                return ElevatorState(state.stop, False, "moving")
            return state  # type: ignore[no-any-return]
        if network is None:
            return ElevatorState(0, False, "idle")
        name, stop = network
        if name == "arrived":
            return ElevatorState(stop, True, "doors_open")
        return ElevatorState(stop, False, "moving" if name == "moving" else "idle")

    def charger_state(self) -> ChargerState:
        """The dock (simulated twin only; no networked charger exists)."""
        if self.local is not None:
            return self.local.charger_state()  # type: ignore[no-any-return]
        return ChargerState(False, False)

    def set_charging(self, on: bool) -> None:
        """Switch charging at the dock (simulated twin only)."""
        if self.local is not None:
            self.local.set_charging(on)


# --------------------------------------------------------------------------- order bookkeeping


@dataclass
class _OrderRun:
    """An order being run: its nodes, edges, action states and progress."""

    order: vda5050.Order
    edges: list[tuple[str, int]]
    states: dict[str, list[str]]  # action id -> [type, status]
    pick: str | None = None
    drop: str | None = None
    node: int = -1  # index of the last node passed
    done: bool = False

    def action_of(self, action_type: str) -> vda5050.OrderAction | None:
        for node in self.order.nodes:
            for action in node.actions:
                if action.action_type == action_type:
                    return action
        return None

    def node_of(self, action_id: str) -> int:
        for i, node in enumerate(self.order.nodes):
            if any(a.action_id == action_id for a in node.actions):
                return i
        return len(self.order.nodes) - 1

    def pass_node(self, index: int) -> None:
        """Count nodes up to ``index`` passed; their plain actions are then FINISHED."""
        index = min(index, len(self.order.nodes) - 1)
        while self.node < index:
            self.node += 1
            for action in self.order.nodes[self.node].actions:
                entry = self.states[action.action_id]
                if action.action_id not in (self.pick, self.drop) and entry[1] not in FINAL:
                    entry[1] = "FINISHED"

    def fail_unfinished(self) -> None:
        for entry in self.states.values():
            if entry[1] not in FINAL:
                entry[1] = "FAILED"
        self.done = True


def _edges(payload: dict[str, Any]) -> list[tuple[str, int]]:
    return sorted(((e["edgeId"], e["sequenceId"]) for e in payload.get("edges", [])),
                  key=lambda e: e[1])


# --------------------------------------------------------------------------- the robot


class RobotProcess:
    """One robot of the fleet: see the module docstring.

    ``sim=True`` builds the simulated building around the robot (start at place ``start``,
    ``battery`` fraction, ``people_per_floor`` people, ``seed``); ``scanner=PORT`` selects
    the real-hardware path: the front scanner on ``PORT``, the rear one on
    ``rear_scanner``, the drive plugin ``drive`` configured by ``hardware``
    (:class:`~executive.fleet.hardware.HardwareConfig`), the pose starting at place
    ``start``; the ports are opened here (:func:`~executive.fleet.hardware.open_hardware_agent`;
    a missing one raises :class:`~executive.errors.SensorError`) and released by
    :meth:`close`. ``clock`` is the simulation clock (default: a
    :class:`~executive.simclock.SimClock` at the time of day, paced at ``speed``; on
    hardware the :class:`~executive.simclock.WallClock`); ``wall`` times the ``state``
    reports (``state_rate_hz``).
    """

    def __init__(
        self,
        *,
        serial: str,
        bus: MessageBus,
        building: Building,
        sim: bool = True,
        scanner: str | None = None,
        clock: Any = None,
        manufacturer: str = vda5050.DEFAULT_MANUFACTURER,
        start: str = "charger",
        battery: float = 1.0,
        speed: float | None = 1.0,
        drive: str | None = None,
        catalog: Any = None,
        seed: int = 0,
        people_per_floor: int = 0,
        state_rate_hz: float = 2.0,
        wall: Callable[[], float] = time.monotonic,
        rear_scanner: str | None = None,
        hardware: HardwareConfig | None = None,
    ) -> None:
        if sim == (scanner is not None):
            raise UserError("choose either --sim or --scanner PORT")
        if not 0.5 <= state_rate_hz <= 10.0:
            raise UserError(f"state rate {state_rate_hz} Hz is outside 0.5..10 Hz")
        if catalog is None:
            from executive.pluginmanager import load_catalog

            catalog = load_catalog()
        self.serial = serial
        self.bus = bus
        self.building = building
        self.catalog = catalog
        self.header = vda5050.HeaderFactory(manufacturer=manufacturer, serial=serial)
        self.state_rate_hz = state_rate_hz
        self.wall = wall
        self.paused = False
        self.errors: list[dict[str, Any]] = []
        self.run: _OrderRun | None = None
        self._instant_states: list[dict[str, Any]] = []
        self._inbox: deque[tuple[str, Any, Any]] = deque()
        self._lock = threading.Lock()
        self._seen_orders: set[tuple[str, int]] = set()
        self.cycles = 0
        self.reports = 0
        if scanner is not None:
            from executive.simclock import WallClock

            self.world: Any = None
            self.clock = clock or WallClock()
            self.devices = NetworkDeviceBus(bus=bus, serial=serial, building=building)
            self.agent: Any = open_hardware_agent(
                serial=serial, building=building, catalog=catalog, clock=self.clock,
                devices=self.devices, scanner=scanner, rear_scanner=rear_scanner,
                drive=drive, config=hardware, start=start)
            return
        from executive.simclock import SimClock

        self.clock = clock or SimClock(start_s=_seconds_of_day(), speed=speed)
        self._build_sim(start=start, battery=battery, seed=seed, people=people_per_floor)
        self.devices = NetworkDeviceBus(bus=bus, serial=serial, building=building,
                                        local=self.agent.bus)
        self.agent.context.devices = self.devices

    # ----------------------------------------------------------------- construction

    def close(self) -> None:
        """Release the hardware (stop the drive, close the ports); nothing in simulation."""
        if self.world is None:
            self.agent.close()

    def _build_sim(self, *, start: str, battery: float, seed: int, people: int) -> None:
        from executive.simulation.world import World, robot_poses

        try:
            poses = robot_poses(self.building, [self.serial], [start])
        except (PlanningError, ValueError) as error:
            raise UserError(f"--start {start}: {error}") from None
        self.world = World(building=self.building,
                           robots={self.serial: (poses[self.serial], battery)},
                           seed=seed, catalog=self.catalog, people_per_floor=people)
        self.agent = ExecutiveAgent(name=self.serial, world=self.world, clock=self.clock,
                                    catalog=self.catalog)

    # ----------------------------------------------------------------- bus

    def topic(self, name: str) -> str:
        """This robot's VDA 5050 topic ``name``."""
        return self.header.topic(name)

    def connect(self) -> None:
        """Last will, connect, subscribe to order / instantActions, announce ONLINE."""
        broken = vda5050.build_connection(self.header, "CONNECTIONBROKEN")
        self.bus.set_will(self.topic("connection"), broken, retain=True)
        hooks = getattr(self.bus, "on_reconnect", None)
        if hooks is not None:
            hooks.append(self._announce)
        self.bus.connect()
        self.devices.start()
        self.bus.subscribe(self.topic("order"), self._on_order)
        self.bus.subscribe(self.topic("instantActions"), self._on_instant)
        self._announce()
        log.info("robot_online", layer="fleet", robot=self.serial)

    def _announce(self) -> None:
        self.bus.publish(self.topic("connection"),
                         vda5050.build_connection(self.header, "ONLINE"), retain=True)

    def disconnect(self) -> None:
        """Announce OFFLINE and close the bus cleanly."""
        self.bus.publish(self.topic("connection"),
                         vda5050.build_connection(self.header, "OFFLINE"), retain=True)
        self.bus.close()

    def _on_order(self, topic: str, payload: dict[str, Any]) -> None:
        try:
            order = vda5050.parse_order(payload)
            edges = _edges(payload)
        except vda5050.MessageError as error:
            log.warning("message_dropped", layer="fleet", topic=topic, reason=str(error))
            return
        if not order.nodes:
            log.warning("message_dropped", layer="fleet", topic=topic, reason="nodes: empty order")
            return
        with self._lock:
            self._inbox.append(("order", order, edges))

    def _on_instant(self, topic: str, payload: dict[str, Any]) -> None:
        try:
            actions = vda5050.parse_instant_actions(payload)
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
        for kind, value, extra in items:
            if kind == "order":
                self._accept(value, extra)
            else:
                for action_type, action_id in value:
                    self._instant(action_type, action_id)

    def _accept(self, order: vda5050.Order, edges: list[tuple[str, int]]) -> None:
        key = (order.order_id, order.order_update_id)
        if key in self._seen_orders or (self.run is not None
                                        and self.run.order.order_id == order.order_id):
            log.info("order_repeated", layer="fleet", robot=self.serial, order=order.order_id)
            return
        self._seen_orders.add(key)
        if self.run is not None and not self.run.done:
            self._abandon("replaced by a new order")
        states = {a.action_id: [a.action_type, "WAITING"]
                  for n in order.nodes for a in n.actions}
        run = _OrderRun(order, edges, states)
        self.run = run
        self.errors = []
        self.devices.codes = OrderCodes(order)
        try:
            task = self._task(run)
        except PlanningError as error:
            self._fail(f"order not runnable: {error}")
            return
        self.agent.start(task, self.clock.now_s())
        active = run.pick or run.drop
        if active is not None:
            run.states[active][1] = "RUNNING"
        log.info("order_accepted", layer="fleet", robot=self.serial, order=order.order_id,
                 nodes=len(order.nodes), task=task.kind, coded=len(self.devices.codes))

    def _task(self, run: _OrderRun) -> Any:
        from executive.simulation.agents import Task

        pick, drop = run.action_of("pick"), run.action_of("drop")
        charge = run.action_of("startCharging")
        run.pick = pick.action_id if pick else None
        run.drop = drop.action_id if drop else None
        job = None
        for action in (pick, drop):
            if action is not None and isinstance(action.parameters.get("job"), str):
                job = action.parameters["job"]
        job = job or run.order.order_id
        if pick is not None and drop is not None:
            return Task("job", job, self._place(pick), self._place(drop))
        if drop is not None:
            return Task("deliver", job, None, self._place(drop))
        if charge is not None:
            run.drop = charge.action_id
            return Task("charge", job)
        last = run.order.nodes[-1]
        name = _nearest_room(self.building, last.x_m, last.y_m, last.floor)
        if name is None:
            raise PlanningError("no room near the order's last node")
        return Task("visit", job, None, self.building.find_place(name))

    def _place(self, action: vda5050.OrderAction) -> Any:
        name = action.parameters.get("place")
        if not isinstance(name, str):
            raise PlanningError(f"action {action.action_id}: no place parameter")
        return self.building.find_place(name)

    def _instant(self, action_type: str, action_id: str) -> None:
        status = "FINISHED"
        if action_type == "cancelOrder":
            if self.run is not None and not self.run.done:
                self._abandon("cancelled")
                log.info("order_cancelled", layer="fleet", robot=self.serial,
                         order=self.run.order.order_id)
            else:
                status = "FAILED"  # VDA 5050: nothing to cancel
        elif action_type == "startPause":
            self.paused = True
            self.agent.robot.drive.send(MotionCommand(0.0, 0.0))
        elif action_type == "stopPause":
            self.paused = False
        self._instant_states.append({"actionId": action_id, "actionType": action_type,
                                     "actionStatus": status})
        self._instant_states = self._instant_states[-10:]
        log.info("instant_action", layer="fleet", robot=self.serial, action=action_type,
                 status=status)

    def _abandon(self, why: str) -> None:
        run = self.run
        if run is None:
            return
        if self.agent.task is not None:
            self.agent.abort(why, self.clock.now_s())
            self.agent.drain()
        run.fail_unfinished()

    def _fail(self, reason: str) -> None:
        run = self.run
        if run is not None:
            run.fail_unfinished()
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

    def step(self) -> None:
        """One cycle: apply what came in, run the executive, step the world, advance time.

        On hardware the cycle waits for the next front scan instead (the scanner paces it)
        and a scanner or drive failure is raised after the FATAL state went out.
        """
        if self.world is None:
            self._hardware_cycle()
            return
        self._apply_inbox()
        self.devices.poll()
        now = self.clock.now_s()
        self._run_agent(now)
        self.world.step(now, CYCLE_S)
        self._progress()
        self.clock.advance(CYCLE_S)

    def _run_agent(self, now: float) -> None:
        if not self.paused:
            events = self.agent.step(now, CYCLE_S)
            if self.agent.task is not None:
                self.cycles += 1
            for event in events:
                self._on_agent_event(event)
        else:
            self.agent.robot.drive.send(MotionCommand(0.0, 0.0))

    def _hardware_cycle(self) -> None:
        try:
            self._apply_inbox()
            self.devices.poll()
            self.agent.sense()
            self._run_agent(self.clock.now_s())
        except SensorError as error:
            self._hardware_failed(error)
            raise
        self._progress()

    def _hardware_failed(self, error: SensorError) -> None:
        """Safe state: fail the order, emergency-stop the drive, report FATAL."""
        log.error("hardware_failed", layer="fleet", robot=self.serial, reason=str(error))
        self.agent.halt()  # first: nothing may move while the order is wound up
        if self.run is not None and not self.run.done:
            try:
                self._abandon("hardware failed")
            except SensorError as second:  # the drive failed too while stopping
                log.error("hardware_failed", layer="fleet", robot=self.serial,
                          reason=str(second))
                self.run.fail_unfinished()
        self.agent.drain()
        self.errors = [{"errorType": "hardwareFailure", "errorLevel": "FATAL",
                        "errorDescription": str(error)[:200]}]
        if getattr(self.bus, "connected", False):
            self.publish_state()

    def _on_agent_event(self, event: Any) -> None:
        run = self.run
        if run is None or run.done:
            return
        if event.kind == "picked_up" and run.pick is not None:
            run.states[run.pick][1] = "FINISHED"
            run.pass_node(run.node_of(run.pick))
            if run.drop is not None:
                run.states[run.drop][1] = "RUNNING"
        elif event.kind in ("delivered", "visited", "charged"):
            for aid in (run.pick, run.drop):
                if aid is not None:
                    run.states[aid][1] = "FINISHED"
            run.pass_node(len(run.order.nodes) - 1)
            run.done = True
            log.info("order_finished", layer="fleet", robot=self.serial, order=run.order.order_id)
        elif event.kind == "failed":
            self._fail(str(event.reason or "mission failed"))
        elif event.kind == "dead":
            run.fail_unfinished()
            self.errors = [{"errorType": "robotDead", "errorLevel": "FATAL",
                            "errorDescription": str(event.reason)}]
        elif event.kind == "incident":
            log.info("incident", layer="fleet", robot=self.serial, reason=event.reason)

    def _progress(self) -> None:
        """Count order nodes the robot's estimate has come near as passed."""
        run = self.run
        if run is None or run.done:
            return
        state = self.agent.context.state
        pose = state.pose
        stop = len(run.order.nodes) - 1
        for aid in (run.pick, run.drop):  # never past a pick or drop not yet done
            if aid is not None and run.states[aid][1] not in FINAL:
                stop = min(stop, run.node_of(aid))
                break
        for i in range(stop, run.node, -1):
            node = run.order.nodes[i]
            if (node.floor in (None, pose.floor)
                    and math.hypot(node.x_m - pose.x_m, node.y_m - pose.y_m) < NODE_REACHED_M):
                run.pass_node(i)
                break

    # ----------------------------------------------------------------- reports

    def report(self) -> vda5050.RobotStateReport:
        """The state to publish now (position: the robot's own estimate)."""
        state = self.agent.context.state
        robot = self.agent.robot
        run = self.run
        command = robot.drive.command if hasattr(robot.drive, "command") else None
        speed = abs(float(getattr(command, "v_mps", 0.0) or 0.0))
        driving = bool(getattr(robot.drive, "moving", speed > 0)) and not self.paused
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
                edge_states = [{"edgeId": e, "sequenceId": s, "released": True}
                               for e, s in run.edges if s > last_seq]
            actions = vda5050.action_states(run.states)
        return vda5050.RobotStateReport(
            order_id=run.order.order_id if run else "",
            order_update_id=run.order.order_update_id if run else 0,
            last_node_id=last_id, last_node_sequence_id=last_seq, driving=driving,
            paused=self.paused, x_m=state.pose.x_m, y_m=state.pose.y_m,
            yaw_rad=state.pose.yaw_rad, floor=state.pose.floor,
            battery_charge=max(0.0, min(100.0, 100.0 * float(robot.battery.charge))),
            charging=bool(robot.charging), node_states=node_states, edge_states=edge_states,
            action_states=actions + list(self._instant_states), errors=list(self.errors),
            velocity_mps=speed if driving else 0.0)

    def publish_state(self) -> dict[str, Any]:
        """Publish (and return) ``state``; ``visualization`` goes out with it."""
        report = self.report()
        message = vda5050.build_state(self.header, report)
        self.bus.publish(self.topic("state"), message)
        self.bus.publish(self.topic("visualization"),
                         vda5050.build_visualization(self.header, report))
        self.reports += 1
        return message

    def run_forever(self, stop: threading.Event | None = None) -> None:
        """Connect, then cycle and report until ``stop`` is set (or interrupted)."""
        stop = stop or threading.Event()
        self.connect()
        period = 1.0 / self.state_rate_hz
        next_report = self.wall()
        try:
            while not stop.is_set():
                self.step()
                now = self.wall()
                if now >= next_report:
                    self.publish_state()
                    next_report = now + period
        finally:
            log.info("robot_stopping", layer="fleet", robot=self.serial, cycles=self.cycles)


def _seconds_of_day() -> float:
    now = datetime.now(UTC).astimezone()
    return now.hour * 3600.0 + now.minute * 60.0 + now.second + now.microsecond / 1e6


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
        x, y = building.corridor(place.corridor).to_global(place.along_m, 0.0)
        d = math.hypot(x - x_m, y - y_m)
        if d < best_d:
            best, best_d = designator, d
    return best
