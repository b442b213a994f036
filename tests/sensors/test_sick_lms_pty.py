"""The sick_lms driver through real pyserial against the simulated LMS on a pty pair."""

from __future__ import annotations

import importlib.metadata
import itertools
import math
from collections.abc import Iterator

import numpy as np
import pytest
import serial

from executive.errors import ConfigError, SensorError
from plugins.sensors import sick_lms
from plugins.sensors.sick_lms import (
    ACK,
    CMD_GET_CONFIG,
    CMD_MODE,
    CMD_SET_CONFIG,
    CMD_STATUS,
    CMD_VARIANT,
    SickLmsSensor,
    decode_telegrams,
    encode_telegram,
    max_range_for,
)
from plugins.sensors.sick_lms_emulator import LmsEmulator, corridor_ranges

FAST_HZ = 400.0  # stream as fast as the pty takes it, not at the line-limited LMS rate


@pytest.fixture
def emulator() -> Iterator[LmsEmulator]:
    """A simulated LMS at its power-on state (9600 baud, 180 deg / 0.5 deg, mm)."""
    emu = LmsEmulator(scan_rate_hz=FAST_HZ).start()
    yield emu
    emu.stop()


@pytest.fixture
def make_sensor() -> Iterator:
    """Build sensors against a device; closes them all at the end."""
    made: list[SickLmsSensor] = []

    def make(device: str, **options: object) -> SickLmsSensor:
        sensor = SickLmsSensor(port=device, **options)
        made.append(sensor)
        return sensor

    yield make
    for sensor in made:
        sensor.close()


def _expected_ranges(angles: np.ndarray, unit: str) -> np.ndarray:
    scale = 0.001 if unit == "mm" else 0.01
    ranges = np.rint(corridor_ranges(0.0, angles) / scale) * scale
    ranges[ranges > max_range_for(unit)] = math.inf
    return ranges


@pytest.mark.parametrize("baud", [38400, 500000])
def test_driver_switches_baud_sets_variant_and_unit_and_receives_scans(
    emulator: LmsEmulator, make_sensor, baud: int
) -> None:
    sensor = make_sensor(emulator.device, baud=baud)
    sensor.open()
    assert emulator.baud == baud and emulator.streaming
    assert emulator.variant == (180, 50) and emulator.unit == "mm"
    assert emulator.commands[:6] == [CMD_STATUS, CMD_MODE, CMD_VARIANT, CMD_GET_CONFIG,
                                     CMD_SET_CONFIG, CMD_MODE]
    scans = list(itertools.islice(sensor.scans(), 8))
    assert all(s.beams == 361 and s.sensor == "sick_lms" for s in scans)
    expected = _expected_ranges(scans[0].angles_rad, "mm")
    for scan in scans:
        np.testing.assert_allclose(scan.ranges_m, expected, atol=1e-9)
    assert np.isinf(scans[0].ranges_m).any()  # the far end of the corridor is out of range
    assert scans[0].angles_rad[0] == pytest.approx(-math.pi / 2)
    assert scans[0].flags is not None
    sensor.close()
    assert not emulator.streaming  # close() stopped continuous output


def test_variant_100_at_quarter_degree_in_cm(emulator: LmsEmulator, make_sensor) -> None:
    sensor = make_sensor(emulator.device, variant_deg=100, resolution_deg=0.25, unit="cm")
    meta = sensor.metadata
    assert meta.beams == 401 and meta.fov_rad == pytest.approx(math.radians(100))
    sensor.open()
    assert emulator.variant == (100, 25) and emulator.unit == "cm"
    scan = next(sensor.scans())
    assert scan.beams == 401
    np.testing.assert_allclose(scan.ranges_m, _expected_ranges(scan.angles_rad, "cm"), atol=1e-9)
    assert scan.max_range_m == pytest.approx(max_range_for("cm"))


def test_nak_is_answered_by_resending(emulator: LmsEmulator, make_sensor) -> None:
    emulator.nak_next(2)
    sensor = make_sensor(emulator.device, timeout_s=0.3)
    sensor.open()
    assert emulator.naks_sent == 2
    assert sensor.counters["retries"] == 2 and sensor.counters["naks"] >= 2
    assert emulator.commands[:3] == [CMD_STATUS] * 3
    assert next(sensor.scans()).beams == 361


def test_no_reply_is_answered_by_resending(emulator: LmsEmulator, make_sensor) -> None:
    sensor = make_sensor(emulator.device, timeout_s=0.15)
    emulator.ignore_next(1)
    sensor.open()
    assert sensor.counters["retries"] == 1 and emulator.streaming


def test_retries_exhausted_name_the_command(emulator: LmsEmulator, make_sensor) -> None:
    sensor = make_sensor(emulator.device, baud=9600, timeout_s=0.1, retries=2)
    emulator.nak_next(1)
    emulator.ignore_next(100)
    with pytest.raises(SensorError, match=r"status request \(command 0x31\) after 3 attempts"):
        sensor.open()
    assert emulator.commands.count(CMD_STATUS) == 3


def test_injected_noise_is_counted_and_scans_still_arrive(make_sensor) -> None:
    with LmsEmulator(scan_rate_hz=FAST_HZ, noise=0.3, seed=7) as emulator:
        sensor = make_sensor(emulator.device, baud=500000)
        sensor.open()
        scans = list(itertools.islice(sensor.scans(), 40))
        expected = _expected_ranges(scans[0].angles_rad, "mm")
        for scan in scans:  # no corrupted scan gets through
            np.testing.assert_allclose(scan.ranges_m, expected, atol=1e-9)
        counters = sensor.counters
        assert emulator.frames_corrupted > 0
        assert counters["crc_errors"] + counters["truncated"] > 0
        assert counters["garbage_bytes"] > 0 and counters["malformed"] == 0
        sensor.close()


def test_silent_scanner_raises_after_the_timeout(emulator: LmsEmulator, make_sensor) -> None:
    sensor = make_sensor(emulator.device, timeout_s=0.3)
    sensor.open()
    stream = sensor.scans()
    next(stream)
    emulator.pause()
    with pytest.raises(SensorError, match=r"no scan from sick_lms on .* within 0\.3 s"):
        for _ in stream:
            pass


def test_a_vanished_line_is_a_sensor_error(make_sensor) -> None:
    emulator = LmsEmulator(scan_rate_hz=FAST_HZ).start()
    sensor = make_sensor(emulator.device, timeout_s=0.3)
    sensor.open()
    stream = sensor.scans()
    next(stream)
    emulator.stop()
    with pytest.raises(SensorError):
        for _ in stream:
            pass
    sensor.close()  # idempotent and quiet on a dead line


def test_emulator_ignores_a_host_at_the_wrong_baud(emulator: LmsEmulator) -> None:
    status = encode_telegram(0, bytes((CMD_STATUS,)))
    port = serial.serial_for_url(emulator.device, baudrate=38400, timeout=0.2)
    try:
        port.write(status)
        assert decode_telegrams(port.read(64))[0] == []
        assert emulator.garbled_rx_bytes >= len(status)
        port.baudrate = 9600
        port.write(status)
        reply = port.read(1 + 4 + 1 + 9 + 1 + 2)  # ACK, header, B1, data, status, CRC
        assert reply[0] == ACK
        (tel,), _ = decode_telegrams(reply)
        assert tel.crc_ok and tel.command == 0xB1 and tel.data.startswith(b"V02")
    finally:
        port.close()


def test_reopen_finds_the_scanner_at_the_session_baud(emulator: LmsEmulator, make_sensor) -> None:
    first = make_sensor(emulator.device, baud=38400, timeout_s=0.15, retries=0)
    first.open()
    first.close()
    assert emulator.baud == 38400  # the scanner keeps its rate until power-off
    second = make_sensor(emulator.device, baud=38400, timeout_s=0.15, retries=0)
    second.open()
    assert next(second.scans()).beams == 361


def test_scans_before_open_is_an_error() -> None:
    with pytest.raises(SensorError, match="not open"):
        next(SickLmsSensor(port="/dev/null").scans())


@pytest.mark.parametrize(
    "options",
    [{"baud": 115200}, {"variant_deg": 180, "resolution_deg": 0.25}, {"unit": "in"},
     {"address": 200}, {"timeout_s": 0}],
)
def test_bad_options_are_config_errors(options: dict) -> None:
    with pytest.raises(ConfigError):
        SickLmsSensor(port="/dev/null", **options)


def test_unopenable_port_is_a_sensor_error() -> None:
    with pytest.raises(SensorError, match="cannot open sick_lms port"):
        SickLmsSensor(port="/nonexistent/tty").open()


def test_registered_as_sick_lms_through_an_entry_point() -> None:
    assert sick_lms.register_sensors() == [SickLmsSensor] and SickLmsSensor.name == "sick_lms"
    points = importlib.metadata.entry_points(group="ariadne")
    assert any(ep.name == "sick_lms" and ep.value == "plugins.sensors.sick_lms" for ep in points)
