"""The roboteq drive: its protocol helpers, and the driver through real pyserial against the
controller emulator on a pty pair (commands, odometry over a driven square, faults)."""

from __future__ import annotations

import math
import time
from collections.abc import Iterator

import pytest
from hypothesis import given
from hypothesis import strategies as st

from executive.datatypes import MotionCommand, Pose, wrap_angle
from executive.errors import ConfigError, SensorError, TelegramError
from plugins.drives.roboteq import (
    RoboteqDrive,
    arc_delta,
    counter_delta,
    parse_ack,
    parse_values,
)
from plugins.drives.roboteq_emulator import RoboteqEmulator

GEOMETRY = {"wheel_base_m": 0.5, "wheel_radius_m": 0.1, "counts_per_rev": 4096,
            "gear_ratio": 10.0}


# --------------------------------------------------------------------------- protocol


def test_answers_parse() -> None:
    assert parse_values("?C", b"C=120:-34") == (120, -34)
    assert parse_values("?DI 3", b"DI=1") == (1,)
    assert parse_values("?V", b"V=120:245:5000") == (120, 245, 5000)
    assert parse_ack("!S 1 5", b"+") is True and parse_ack("!S 1 5", b"-") is False


@pytest.mark.parametrize(("query", "line", "offset"), [
    ("?C", b"C=12x4:7", 4),   # a letter inside the first field
    ("?C", b"C=12:", 5),      # an empty second field
    ("?C", b"V=12:4", 0),     # the answer to another query
    ("?C", b"C:12", 1),       # no '='
    ("?V", b"V=1:+-2", 5),    # a second sign
])
def test_a_bad_answer_names_the_query_and_the_offset(query: str, line: bytes,
                                                     offset: int) -> None:
    with pytest.raises(TelegramError) as caught:
        parse_values(query, line)
    assert caught.value.offset == offset
    assert repr(query) in str(caught.value) and str(caught.value).startswith(f"byte {offset}:")


@given(st.lists(st.integers(-(2**31), 2**31 - 1), min_size=1, max_size=4))
def test_values_round_trip(values: list[int]) -> None:
    line = ("C=" + ":".join(str(v) for v in values)).encode()
    assert parse_values("?C", line) == tuple(values)


@given(st.binary(max_size=40))
def test_any_answer_parses_or_is_a_telegram_error(line: bytes) -> None:
    try:
        parse_values("?C", line)
    except TelegramError as error:
        assert 0 <= error.offset <= len(line)


@given(st.integers(-(2**31), 2**31 - 1), st.integers(-100000, 100000))
def test_counter_delta_crosses_the_wrap(start: int, step: int) -> None:
    wrapped = (start + step + 2**31) % 2**32 - 2**31
    assert counter_delta(wrapped, start) == step


@given(st.floats(-2.0, 2.0), st.floats(-2.0, 2.0))
def test_arc_delta_matches_the_unicycle(left_m: float, right_m: float) -> None:
    delta = arc_delta(left_m, right_m, 0.5)
    # integrate the same motion in small steps
    pose, n = Pose(), 2000
    for _ in range(n):
        pose = pose.compose(Pose((left_m + right_m) / 2 / n, 0.0, (right_m - left_m) / 0.5 / n))
    assert delta.x_m == pytest.approx(pose.x_m, abs=2e-3)
    assert delta.y_m == pytest.approx(pose.y_m, abs=2e-3)
    assert wrap_angle(delta.yaw_rad - pose.yaw_rad) == pytest.approx(0.0, abs=1e-6)


def test_bad_options_are_config_errors() -> None:
    with pytest.raises(ConfigError, match="wheel_radius_m"):
        RoboteqDrive(port="x", wheel_base_m=0.5, wheel_radius_m=0.0, counts_per_rev=4096)
    with pytest.raises(ConfigError, match="channel"):
        RoboteqDrive(port="x", left_channel=1, right_channel=1, **GEOMETRY)
    with pytest.raises(ConfigError, match="battery"):
        RoboteqDrive(port="x", battery_empty_v=27.0, battery_full_v=22.0, **GEOMETRY)


def test_rpm_conversion_and_clamp() -> None:
    drive = RoboteqDrive(port="x", **GEOMETRY)
    left, right = drive.rpm_of(MotionCommand(0.5, 0.0))
    # 0.5 m/s on a 0.1 m wheel is 0.796 rev/s of the wheel, 10x that of the motor
    assert left == right == pytest.approx(0.5 / (2 * math.pi * 0.1) * 60 * 10)
    left, right = drive.rpm_of(MotionCommand(0.0, 1.0))
    assert left == pytest.approx(-right) and right > 0  # turning left: the right wheel leads
    slow = RoboteqDrive(port="x", max_rpm=100.0, **GEOMETRY)
    left, right = slow.rpm_of(MotionCommand(0.5, 0.5))
    assert max(abs(left), abs(right)) == pytest.approx(100.0)
    fast_left, fast_right = drive.rpm_of(MotionCommand(0.5, 0.5))
    assert left / right == pytest.approx(fast_left / fast_right)  # the curvature is kept


# --------------------------------------------------------------------------- on a pty


@pytest.fixture
def emulator() -> Iterator[RoboteqEmulator]:
    """A controller driving a base of the test geometry, starting at the origin."""
    emu = RoboteqEmulator(counts_per_rev=4096, wheel_base_m=0.5, wheel_radius_m=0.1,
                          gear_ratio=10.0, battery_v=24.5).start()
    yield emu
    emu.stop()


@pytest.fixture
def drive(emulator: RoboteqEmulator) -> Iterator[RoboteqDrive]:
    """The driver on the emulator's pty, opened."""
    d = RoboteqDrive(port=emulator.device, max_speed_mps=2.0, max_omega_radps=4.0,
                     timeout_s=0.1, retries=1, payload_input=3, **GEOMETRY)
    d.open()
    yield d
    d.close()


def test_open_checks_the_controller_sets_its_watchdog_and_releases_it(
        emulator: RoboteqEmulator, drive: RoboteqDrive) -> None:
    assert emulator.commands == ["?FID", "^RWD 500", "!MG", "!S 1 0", "!S 2 0", "?C"]
    assert emulator.watchdog_s == pytest.approx(0.5) and not emulator.estopped


def test_send_commands_both_wheels(emulator: RoboteqEmulator, drive: RoboteqDrive) -> None:
    drive.send(MotionCommand(0.4, 0.8))
    left, right = drive.rpm_of(MotionCommand(0.4, 0.8))
    assert emulator.commands[-2:] == [f"!S 1 {round(left)}", f"!S 2 {round(right)}"]
    assert emulator.rpm == (round(left), round(right)) and drive.moving
    drive.send(MotionCommand(0.0, 0.0))
    assert emulator.rpm == (0.0, 0.0) and not drive.moving


def test_battery_and_payload_switch(emulator: RoboteqEmulator, drive: RoboteqDrive) -> None:
    assert drive.battery_v() == pytest.approx(24.5)
    assert drive.battery_fraction() == pytest.approx((24.5 - 22.0) / 5.0)
    assert drive.payload_present() is False
    emulator.set_input(3, True)
    assert drive.payload_present() is True


def _drive_until(drive: RoboteqDrive, pose: Pose, command: MotionCommand,
                 done: callable) -> Pose:  # type: ignore[valid-type]
    deadline = time.monotonic() + 5.0
    while not done(pose):
        assert time.monotonic() < deadline, "the base did not get there"
        drive.send(command)
        pose = pose.compose(drive.odometry())
        time.sleep(0.002)
    drive.send(MotionCommand(0.0, 0.0))
    return pose.compose(drive.odometry())


def test_odometry_over_a_driven_square_matches_the_base(emulator: RoboteqEmulator,
                                                        drive: RoboteqDrive) -> None:
    pose = Pose()
    for _ in range(4):
        start = pose
        pose = _drive_until(drive, pose, MotionCommand(1.5, 0.0),
                            lambda p, s=start: math.hypot(p.x_m - s.x_m, p.y_m - s.y_m) >= 0.5)
        heading = pose.yaw_rad
        pose = _drive_until(drive, pose, MotionCommand(0.0, 3.0),
                            lambda p, h=heading: wrap_angle(p.yaw_rad - h) >= math.pi / 2)
    time.sleep(0.02)
    pose = pose.compose(drive.odometry())
    truth = emulator.pose
    # the encoders' dead reckoning agrees with the base's true motion...
    assert math.hypot(pose.x_m - truth.x_m, pose.y_m - truth.y_m) < 0.02
    assert abs(wrap_angle(pose.yaw_rad - truth.yaw_rad)) < math.radians(2.0)
    # ...which was a square: back near the start, heading the same way
    assert math.hypot(truth.x_m, truth.y_m) < 0.15
    assert abs(wrap_angle(truth.yaw_rad)) < math.radians(10.0)
    assert drive.distance_m == pytest.approx(2.0, abs=0.15)


def test_a_silent_controller_times_out_and_the_motors_stop(emulator: RoboteqEmulator,
                                                           drive: RoboteqDrive) -> None:
    drive.send(MotionCommand(0.5, 0.0))
    assert emulator.rpm[0] > 0
    emulator.silence()
    started = time.monotonic()
    with pytest.raises(SensorError, match=r"no answer to '!S 1 \d+' within 0\.1 s .*silent"):
        drive.send(MotionCommand(0.5, 0.0))
    assert time.monotonic() - started < 1.0
    assert drive.fault is not None and not drive.moving
    assert drive.command == MotionCommand(0.0, 0.0)
    drive.send(MotionCommand(0.0, 0.0))  # stopping stays possible (a no-op)
    with pytest.raises(SensorError, match="silent"):
        drive.send(MotionCommand(0.3, 0.0))
    # the controller's own watchdog stops the motors the host no longer commands
    deadline = time.monotonic() + 2.0
    while emulator.rpm != (0.0, 0.0):
        assert time.monotonic() < deadline, "the motors kept running"
        time.sleep(0.02)
    assert emulator.watchdog_trips == 1


def test_garbage_is_an_error_with_the_command_and_offset_and_stops_the_motors(
        emulator: RoboteqEmulator, drive: RoboteqDrive) -> None:
    drive.send(MotionCommand(0.5, 0.0))
    emulator.garble(answer=b"C=12x4:7")
    with pytest.raises(TelegramError) as caught:
        drive.odometry()
    assert caught.value.offset == 4
    assert "'?C'" in str(caught.value) and drive.port in str(caught.value)
    deadline = time.monotonic() + 1.0
    while not emulator.estopped:  # the driver sent !EX on its way out
        assert time.monotonic() < deadline
        time.sleep(0.01)
    assert emulator.rpm == (0.0, 0.0) and emulator.commands[-1] == "!EX"


def test_random_garbage_to_a_command_is_an_error(emulator: RoboteqEmulator,
                                                 drive: RoboteqDrive) -> None:
    emulator.garble()
    with pytest.raises(TelegramError, match=r"'!S 1 \d+'"):
        drive.send(MotionCommand(0.2, 0.0))


def test_a_refused_command_is_an_error(emulator: RoboteqEmulator) -> None:
    d = RoboteqDrive(port=emulator.device, left_channel=2, right_channel=1, **GEOMETRY)
    d.open()
    emulator.garble(answer=b"-")
    with pytest.raises(SensorError, match=r"refused '!S 1 \d+'"):
        d.send(MotionCommand(0.2, 0.0))
    d.close()


def test_a_missing_port_is_a_sensor_error() -> None:
    d = RoboteqDrive(port="/dev/does-not-exist", **GEOMETRY)
    with pytest.raises(SensorError, match="cannot open roboteq port /dev/does-not-exist"):
        d.open()


def test_a_silent_controller_fails_open(emulator: RoboteqEmulator) -> None:
    emulator.silence()
    d = RoboteqDrive(port=emulator.device, timeout_s=0.05, retries=0, **GEOMETRY)
    with pytest.raises(SensorError, match=r"no answer to '\?FID'"):
        d.open()
    d.close()  # nothing left open


def test_the_drive_is_registered() -> None:
    from executive.pluginmanager import load_catalog

    assert load_catalog().get("drive", "roboteq") is RoboteqDrive
