"""``ariadne scans info|replay``: the --json contracts, zones, speed, formats, bad input."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from typer.testing import CliRunner

from executive.cli.scans import app, detect_format
from executive.errors import ConfigError, UserError

from .conftest import DATA

BROKEN = DATA / "laser" / "broken.log"
ZONES = DATA / "zones"
runner = CliRunner()

INFO_KEYS = {"scans", "malformed_lines", "beams", "fov_deg", "rate_hz", "sensor"}
REPLAY_KEYS = {"stamp", "valid_beams", "zone", "nearest_m", "speed_limit_mps"}


def _json_lines(output: str) -> list[dict]:
    return [json.loads(line) for line in output.splitlines() if line.strip()]


def test_info_json_on_a_broken_log() -> None:
    result = runner.invoke(app, ["info", str(BROKEN), "--json"])
    assert result.exit_code == 0, result.output
    info = json.loads(result.stdout)
    assert info.keys() >= INFO_KEYS
    assert info["sensor"] == "carmen" and info["scans"] == 4
    assert info["malformed_lines"] == 9 and info["beams"] == 5
    assert info["fov_deg"] == pytest.approx(180.0)
    assert info["rate_hz"] == pytest.approx(3 / 0.5)  # 4 scans over 10.0 .. 10.5 s
    assert isinstance(info["scans"], int) and isinstance(info["rate_hz"], float)


def test_info_on_a_real_log(laser_dir: Path) -> None:
    result = runner.invoke(app, ["info", str(laser_dir / "csail-corrected.log.gz"), "--json"])
    assert result.exit_code == 0, result.output
    info = json.loads(result.stdout)
    assert (info["scans"], info["beams"], info["malformed_lines"]) == (406, 361, 0)


def test_info_text_names_every_field() -> None:
    result = runner.invoke(app, ["info", str(BROKEN)])
    assert result.exit_code == 0
    for key in INFO_KEYS:
        assert key in result.stdout


def test_replay_json_one_object_per_scan() -> None:
    result = runner.invoke(app, ["replay", str(BROKEN), "--json"])
    assert result.exit_code == 0, result.output
    rows = _json_lines(result.stdout)
    assert len(rows) == 4
    assert all(row.keys() >= REPLAY_KEYS for row in rows)
    assert [row["stamp"] for row in rows] == [10.0, 10.2, 10.4, 10.5]
    assert {row["zone"] for row in rows} <= {"free", "warning", "protection"}
    first = rows[0]
    assert first["valid_beams"] == 3  # two of five beams had no return
    # 0.5 m to the left of a scanner mounted 0.1 m ahead (PARAM robot_frontlaser_offset)
    assert first["zone"] == "warning" and first["nearest_m"] == pytest.approx(0.26 ** 0.5)


def test_replay_with_zones_file_and_speed(tmp_path: Path) -> None:
    log = tmp_path / "ahead.log"
    log.write_text("FLASER 3 5.0 1.2 5.0 0 0 0 0 0 0 1.0 h 1.0\n")  # 1.2 m straight ahead
    args = ["replay", str(log), "--zones", str(ZONES / "good.yaml"), "--json", "--speed"]
    (slow,) = _json_lines(runner.invoke(app, [*args, "0.2"]).stdout)
    (fast,) = _json_lines(runner.invoke(app, [*args, "1.0"]).stdout)
    assert (slow["zone"], slow["zone_name"], slow["speed_limit_mps"]) == (
        "warning", "slow_down", 0.25)
    assert (fast["zone"], fast["zone_name"], fast["speed_limit_mps"]) == (
        "protection", "stop_fast", 0.0)
    assert fast["cluster_length_m"] == 0.0 and fast["nearest_m"] == pytest.approx(1.2)


def test_replay_summary_without_json() -> None:
    result = runner.invoke(app, ["replay", str(BROKEN)])
    assert result.exit_code == 0
    assert "scans            4" in result.stdout and "malformed_lines  9" in result.stdout


def test_replay_ros_bag(tmp_path: Path) -> None:
    pytest.importorskip("rosbags")
    import numpy as np
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore

    typestore = get_typestore(Stores.ROS2_HUMBLE)
    types = typestore.types
    folder = tmp_path / "bag"
    with Writer(folder, version=8) as writer:
        conn = writer.add_connection("/scan", "sensor_msgs/msg/LaserScan", typestore=typestore)
        for i in range(3):
            ranges = np.full(181, 4.0, dtype=np.float32)
            ranges[90] = 0.25
            msg = types["sensor_msgs/msg/LaserScan"](
                header=types["std_msgs/msg/Header"](
                    stamp=types["builtin_interfaces/msg/Time"](sec=i, nanosec=0),
                    frame_id="laser"),
                angle_min=-1.5707963, angle_max=1.5707963, angle_increment=3.1415927 / 180,
                time_increment=0.0, scan_time=0.1, range_min=0.05, range_max=20.0,
                ranges=ranges, intensities=np.zeros(0, dtype=np.float32))
            writer.write(conn, (i + 1) * 10**9,
                         typestore.serialize_cdr(msg, "sensor_msgs/msg/LaserScan"))
    info = json.loads(runner.invoke(app, ["info", str(folder), "--json"]).stdout)
    assert (info["sensor"], info["scans"], info["beams"]) == ("rosbag", 3, 181)
    rows = _json_lines(runner.invoke(app, ["replay", str(folder), "--json"]).stdout)
    assert len(rows) == 3 and {r["zone"] for r in rows} == {"protection"}
    assert rows[0]["nearest_m"] == pytest.approx(0.25)


def test_missing_log_is_a_one_line_user_error(tmp_path: Path) -> None:
    for command in ("info", "replay"):
        result = runner.invoke(app, [command, str(tmp_path / "nope.log"), "--json"])
        assert isinstance(result.exception, UserError)
        assert result.exception.exit_code == 2
        assert "\n" not in str(result.exception) and "nope.log" in str(result.exception)


def test_bad_zones_file_is_a_located_config_error() -> None:
    bad = ZONES / "bad" / "bad_type.yaml"
    result = runner.invoke(app, ["replay", str(BROKEN), "--zones", str(bad)])
    assert isinstance(result.exception, ConfigError)
    assert str(result.exception).startswith(f"{bad}:4:11:")


def test_format_detection(tmp_path: Path) -> None:
    assert detect_format(BROKEN) == "carmen"
    bag_dir = tmp_path / "ros2"
    bag_dir.mkdir()
    (bag_dir / "metadata.yaml").write_text("rosbag2_bagfile_information: {}\n")
    assert detect_format(bag_dir) == "rosbag"
    (tmp_path / "x.bag").touch()
    assert detect_format(tmp_path / "x.bag") == "rosbag"
    sniffed = tmp_path / "laser.txt"
    shutil.copy(BROKEN, sniffed)
    assert detect_format(sniffed) == "carmen"
    ros1 = tmp_path / "data.dat"
    ros1.write_bytes(b"#ROSBAG V2.0\n")
    assert detect_format(ros1) == "rosbag"
    other = tmp_path / "notes.txt"
    other.write_text("hello world\n")
    with pytest.raises(UserError, match="--format"):
        detect_format(other)
    with pytest.raises(UserError, match="no metadata.yaml"):
        detect_format(tmp_path)


def test_format_option_forces_the_sensor(tmp_path: Path) -> None:
    renamed = tmp_path / "scans.dat"
    shutil.copy(BROKEN, renamed)
    renamed.write_bytes(b"junk\n" + renamed.read_bytes())  # content sniffing would fail
    result = runner.invoke(app, ["info", str(renamed), "--format", "carmen", "--json"])
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["malformed_lines"] == 10
