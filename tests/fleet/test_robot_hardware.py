"""The robot process on real hardware, emulated on pseudo-terminals: two SICK LMS emulators
raycasting robobench's C2 corridor from the true pose of the base a RoboteQ emulator drives,
the ``sick_lms`` and ``roboteq`` drivers through real pyserial, the in-process bus.

Time is the wall clock: the scanners stream at 16 Hz and pace the executive. Every message
the robot sends or accepts is validated against the official VDA 5050 schemas.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import pytest

from executive.datatypes import JobState, Pose
from executive.errors import ConfigError, NotBuiltError, SensorError, UserError
from executive.fleet.bus import InProcessBus
from executive.fleet.hardware import (
    FRONT_MOUNT,
    REAR_MOUNT,
    HardwareConfig,
    load_hardware_config,
)
from executive.fleet.robot import RobotProcess
from executive.pluginmanager import load_catalog, make_catalog
from executive.simulation.world import robot_poses
from plugins.drives.roboteq_emulator import RoboteqEmulator
from plugins.sensors.sick_lms_emulator import LmsEmulator
from plugins.sensors.simulated_laser import SimulatedLaserSensor
from tests.fleet.hub import FleetHub, validate_all

START = "C2-T16"  # near end of corridor 0 (21.9 m), level 0; the jobs lie ahead
GEOMETRY = {"wheel_base_m": 0.5, "wheel_radius_m": 0.1, "counts_per_rev": 4096,
            "gear_ratio": 10.0}
PAYLOAD_INPUT = 3
SCAN_HZ = 16.0


class HardwareRig(FleetHub):
    """Emulated base and scanners, network door/elevator controllers, a dispatcher and the
    robot process on the real-hardware path."""

    def __init__(self, building: Any, tmp_path: Any, *, rear: bool = True) -> None:
        self.building = building
        self.start_pose = robot_poses(building, ["r1"], [START])["r1"]
        self.base = RoboteqEmulator(counts_per_rev=GEOMETRY["counts_per_rev"],
                                    wheel_base_m=GEOMETRY["wheel_base_m"],
                                    wheel_radius_m=GEOMETRY["wheel_radius_m"],
                                    gear_ratio=GEOMETRY["gear_ratio"], pose=self.start_pose,
                                    battery_v=26.0).start()
        self.front = LmsEmulator(scan_rate_hz=SCAN_HZ, ranges_fn=self._scene(FRONT_MOUNT)).start()
        self.rear = (LmsEmulator(scan_rate_hz=SCAN_HZ, ranges_fn=self._scene(REAR_MOUNT)).start()
                     if rear else None)
        super().__init__(building, tmp_path)
        config = HardwareConfig(drive={"port": self.base.device, "timeout_s": 0.3,
                                       "payload_input": PAYLOAD_INPUT, **GEOMETRY},
                                scanner={"baud": 500000, "unit": "cm", "timeout_s": 3.0})
        self.robot = RobotProcess(serial="r1", bus=self.hub.client(), building=building,
                                  sim=False, scanner=self.front.device,
                                  rear_scanner=self.rear.device if self.rear else None,
                                  drive="roboteq", hardware=config, start=START,
                                  catalog=self.catalog)
        self.robot.connect()
        self.robot.publish_state()

    def _scene(self, mount: Pose) -> Callable[[float, Any], Any]:
        laser = SimulatedLaserSensor(building=self.building, level=0, beams=361,
                                     max_range_m=30.0, mount=mount)
        return lambda t_s, angles: laser.ranges_at(self.base.pose)

    def run(self, until: Callable[[], bool], seconds: float) -> bool:
        """Cycle the robot (state every 8 cycles) until ``until()`` or ``seconds`` worth of
        scans at 16 Hz: a budget of cycles, so a slow first cycle (numba compiling the
        feature extractor) or a loaded machine does not eat it."""
        for k in range(1, int(seconds * SCAN_HZ) + 1):
            self.robot.step()
            if k % 8 == 0:
                self.robot.publish_state()
                if until():
                    return True
        return bool(until())

    def states(self) -> list[dict[str, Any]]:
        return [p for t, p in self.messages if t.endswith("/state")]

    def close(self) -> None:
        self.robot.close()
        for emulator in (self.base, self.front, self.rear):
            if emulator is not None:
                emulator.stop()
        super().close()


@pytest.fixture
def rig(building, tmp_path):  # type: ignore[no-untyped-def]
    r = HardwareRig(building, tmp_path)
    yield r
    r.close()


def _moved_m(state: dict[str, Any], pose: Pose) -> float:
    position = state["agvPosition"]
    return math.hypot(position["x"] - pose.x_m, position["y"] - pose.y_m)


def test_it_connects_reports_its_position_accepts_an_order_and_drives(rig, vda_schema):  # type: ignore[no-untyped-def]
    first = rig.states()[-1]
    assert first["agvPosition"]["mapId"] == "level0" and first["driving"] is False
    assert _moved_m(first, rig.start_pose) < 0.05  # the start place, as --start says
    assert first["batteryState"]["batteryCharge"] == pytest.approx(80.0)  # 26 V of 22..27
    counts = rig.base.counts
    job, _ = rig.store.submit(pickup="C2-T17", delivery="C2-T18")
    assert rig.dispatcher.dispatch() == 1
    assert rig.run(lambda: _moved_m(rig.states()[-1], rig.start_pose) > 1.0, 15.0)
    state = rig.states()[-1]
    order = next(p for t, p in rig.messages if t.endswith("/order"))
    assert state["orderId"] == order["orderId"] and state["errors"] == []
    assert any(s["driving"] for s in rig.states())
    assert rig.base.counts[0] - counts[0] > 1000 and rig.base.counts[1] - counts[1] > 1000
    # the estimate is the robot's own and follows the true base along the corridor
    truth = rig.base.pose
    assert _moved_m(state, truth) < 0.3
    assert rig.robot.agent.context.state.corridor == 0
    assert rig.store.get(job.id).state is JobState.ASSIGNED
    kinds = validate_all(rig.messages, vda_schema)
    assert {"connection", "state", "visualization", "order"} <= kinds


def test_a_silent_controller_fails_the_order_reports_fatal_and_stops(rig, vda_schema):  # type: ignore[no-untyped-def]
    rig.store.submit(pickup="C2-T17", delivery="C2-T18")
    assert rig.dispatcher.dispatch() == 1
    assert rig.run(lambda: rig.base.rpm != (0.0, 0.0), 10.0)
    rig.base.silence()
    with pytest.raises(SensorError, match="silent"):
        rig.run(lambda: False, 5.0)
    state = rig.states()[-1]
    assert state["errors"][0]["errorType"] == "hardwareFailure"
    assert state["errors"][0]["errorLevel"] == "FATAL" and state["driving"] is False
    statuses = {a["actionType"]: a["actionStatus"] for a in state["actionStates"]}
    assert statuses["pick"] == "FAILED" and statuses["drop"] == "FAILED"
    deadline = time.monotonic() + 2.0
    while rig.base.rpm != (0.0, 0.0):  # the controller's watchdog
        assert time.monotonic() < deadline, "the motors kept running"
        time.sleep(0.02)
    validate_all(rig.messages, vda_schema)


def test_a_silent_scanner_emergency_stops_the_drive(rig):  # type: ignore[no-untyped-def]
    rig.store.submit(pickup="C2-T17", delivery="C2-T18")
    assert rig.dispatcher.dispatch() == 1
    assert rig.run(lambda: rig.base.rpm != (0.0, 0.0), 10.0)
    rig.front.pause()
    with pytest.raises(SensorError, match="no scan"):
        rig.run(lambda: False, 5.0)
    assert rig.base.estopped and rig.base.rpm == (0.0, 0.0)
    assert rig.states()[-1]["errors"][0]["errorType"] == "hardwareFailure"
    rig.front.resume()  # so that closing the scanner is answered at once


@pytest.mark.slow
def test_a_job_is_delivered_with_the_payload_switch(rig, vda_schema):  # type: ignore[no-untyped-def]
    job, _ = rig.store.submit(pickup="C2-T17", delivery="C2-T18")
    assert rig.dispatcher.dispatch() == 1
    display = rig.robot.agent.context
    assert rig.run(lambda: "load" in display.display, 30.0), "never waited to be loaded"
    rig.base.set_input(PAYLOAD_INPUT, True)  # someone puts the mail on board
    assert rig.run(lambda: rig.store.get(job.id).state is JobState.PICKED_UP, 5.0)
    assert rig.run(lambda: "take" in display.display, 30.0), "never offered the load"
    rig.base.set_input(PAYLOAD_INPUT, False)
    assert rig.run(lambda: rig.store.get(job.id).state is JobState.DELIVERED, 5.0)
    place = rig.building.find_place("C2-T18")
    along = rig.robot.agent.context.state.along_m
    assert abs(along - place.along_m) < 0.5
    validate_all(rig.messages, vda_schema)


# --------------------------------------------------------------------------- set-up errors


def test_without_a_real_drive_plugin_the_hardware_path_is_not_built(building):  # type: ignore[no-untyped-def]
    import plugins.sensors.sick_lms
    import plugins.world.drive

    catalog = make_catalog([("sick_lms", plugins.sensors.sick_lms),
                            ("sim_drive", plugins.world.drive)], load_entry_points=False)
    with pytest.raises(NotBuiltError, match="no real drive plugin"):
        RobotProcess(serial="r1", bus=InProcessBus(), building=building, sim=False,
                     scanner="/dev/ttyUSB0", catalog=catalog)


def test_missing_geometry_is_a_config_error(building):  # type: ignore[no-untyped-def]
    with pytest.raises(ConfigError, match="roboteq needs counts_per_rev, port"):
        RobotProcess(serial="r1", bus=InProcessBus(), building=building, sim=False,
                     scanner="/dev/ttyUSB0", drive="roboteq")


def test_a_missing_port_is_a_sensor_error(building):  # type: ignore[no-untyped-def]
    config = HardwareConfig(drive={"port": "/dev/no-such-controller", **GEOMETRY})
    with pytest.raises(SensorError, match="cannot open roboteq port /dev/no-such-controller"):
        RobotProcess(serial="r1", bus=InProcessBus(), building=building, sim=False,
                     scanner="/dev/ttyUSB0", drive="roboteq", hardware=config)


def test_a_simulated_drive_is_refused(building):  # type: ignore[no-untyped-def]
    with pytest.raises(UserError, match="simulated drive"):
        RobotProcess(serial="r1", bus=InProcessBus(), building=building, sim=False,
                     scanner="/dev/ttyUSB0", drive="sim_diff_drive")


def test_the_robot_config_file(tmp_path):  # type: ignore[no-untyped-def]
    path = tmp_path / "robot.yaml"
    path.write_text("drive:\n  port: /dev/ttyACM0\n  wheel_base_m: 0.52\n"
                    "scanner:\n  baud: 500000\nrear_mount: {x_m: -0.35, yaw_deg: 180}\n")
    config = load_hardware_config(path)
    assert config.drive == {"port": "/dev/ttyACM0", "wheel_base_m": 0.52}
    assert config.scanner == {"baud": 500000}
    assert config.rear_mount == Pose(-0.35, 0.0, math.pi) and config.front_mount == FRONT_MOUNT
    assert config.with_drive(port="/dev/ttyUSB1", baud=None).drive["port"] == "/dev/ttyUSB1"
    path.write_text("drive:\n  port: /dev/ttyACM0\nwheels: 2\n")
    with pytest.raises(ConfigError, match=r"robot\.yaml:3:1: unknown key 'wheels'"):
        load_hardware_config(path)


def test_an_unknown_drive_option_points_at_its_line(building, tmp_path):  # type: ignore[no-untyped-def]
    path = tmp_path / "robot.yaml"
    path.write_text("drive:\n  port: /dev/ttyACM0\n  wheel_bse_m: 0.5\n")
    with pytest.raises(ConfigError, match=r"robot\.yaml:3:3: roboteq takes no option "
                                          r"'wheel_bse_m'"):
        RobotProcess(serial="r1", bus=InProcessBus(), building=building, sim=False,
                     scanner="/dev/ttyUSB0", hardware=load_hardware_config(path))


def test_the_robot_command_reports_a_missing_port_in_one_line():  # type: ignore[no-untyped-def]
    from tests.conftest import run_ariadne

    done = run_ariadne("robot", "--scanner", "/dev/no-such-scanner", "--drive", "roboteq",
                       "--drive-port", "/dev/no-such-controller",
                       "--drive-option", "wheel_base_m=0.5", "--drive-option",
                       "wheel_radius_m=0.1", "--drive-option", "counts_per_rev=4096",
                       "--broker", "mqtt://127.0.0.1:1", "--start", START, timeout=60)
    assert done.returncode == 2, done.stderr
    lines = [line for line in done.stderr.splitlines() if line.startswith("ariadne:")]
    assert len(lines) == 1, done.stderr
    assert lines[0].startswith("ariadne: cannot open roboteq port /dev/no-such-controller: ")
    assert "Traceback" not in done.stderr


@pytest.mark.slow
@pytest.mark.service
def test_the_robot_command_ends_in_one_line_when_the_controller_goes_silent(broker, building):  # type: ignore[no-untyped-def]
    import subprocess
    import sys

    from executive.fleet.bus import MqttBus
    from tests.conftest import ROOT

    rig_base = RoboteqEmulator(counts_per_rev=4096, battery_v=26.0).start()
    front = LmsEmulator(scan_rate_hz=SCAN_HZ).start()  # a static corridor scene
    states: list[dict[str, Any]] = []
    watcher = MqttBus(broker.url, client_id="hardware-test-watcher")
    watcher.connect()
    watcher.subscribe("uagv/v2/ariadne/rh/state", lambda t, p: states.append(p))
    options = [a for k, v in GEOMETRY.items() for a in ("--drive-option", f"{k}={v}")]
    proc = subprocess.Popen(
        [sys.executable, "-m", "executive", "robot", "--scanner", front.device, "--drive",
         "roboteq", "--drive-port", rig_base.device, *options, "--serial", "rh",
         "--broker", broker.url, "--start", START], cwd=ROOT, stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60.0
        while not states:
            assert time.monotonic() < deadline and proc.poll() is None, "no state came"
            time.sleep(0.05)
        assert states[-1]["agvPosition"]["mapId"] == "level0"
        rig_base.silence()
        _, stderr = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
        watcher.close()
        rig_base.stop()
        front.stop()
    assert proc.returncode == 2, stderr
    lines = [line for line in stderr.splitlines() if line.startswith("ariadne:")]
    assert len(lines) == 1 and "silent" in lines[0], stderr
    assert "Traceback" not in stderr
    assert states[-1]["errors"][0]["errorType"] == "hardwareFailure"


# --------------------------------------------------------------------------- the agent's shape


def test_the_hardware_agent_replaces_exactly_the_methods_it_documents():  # type: ignore[no-untyped-def]
    import inspect

    from executive.fleet.hardware import HardwareAgent
    from executive.simulation.agents import ExecutiveAgent

    def methods(cls: type) -> set[str]:
        return {n for n, v in vars(cls).items() if inspect.isfunction(v) or isinstance(v, property)}

    assert methods(HardwareAgent) & methods(ExecutiveAgent) == HardwareAgent.REPLACED


def test_the_hardware_agent_sets_every_attribute_the_simulated_agent_sets(building):  # type: ignore[no-untyped-def]
    """``HardwareAgent.__init__`` does not call the simulated agent's: whatever that sets, the
    inherited methods may read, so the hardware agent must set it too (no port is opened)."""
    from executive.fleet.hardware import HardwareAgent
    from executive.simclock import SimClock, WallClock
    from executive.simulation.agents import ExecutiveAgent
    from executive.simulation.world import World

    catalog = load_catalog()
    pose = robot_poses(building, ["r1"], [START])["r1"]
    world = World(building=building, robots={"r1": (pose, 1.0)}, seed=0, catalog=catalog)
    simulated = ExecutiveAgent(name="r1", world=world, clock=SimClock(start_s=0.0),
                               catalog=catalog)
    clock = WallClock()
    scanner = catalog.get("sensor", "sick_lms")(port="/dev/no-such-scanner", clock=clock.now_s)
    drive = catalog.get("drive", "roboteq")(port="/dev/no-such-controller", **GEOMETRY)
    hardware = HardwareAgent(name="r1", building=building, clock=clock, catalog=catalog,
                             drive=drive, scanners=[(scanner, FRONT_MOUNT)], start=pose,
                             devices=simulated.bus)
    assert set(vars(simulated)) - set(vars(hardware)) == set()
    assert hardware.world is None and hardware.pose_errors_m == []
    assert hardware.context.state.corridor == 0 and not hardware.busy
