"""ROS bag replay: ROS 1 and ROS 2 bags written here with rosbags' own writers."""

from __future__ import annotations

import builtins
import io
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from executive.errors import ConfigError, UserError
from executive.logs import configure_logging
from executive.pluginmanager import load_catalog

pytest.importorskip("rosbags", reason="the rosbag replay needs the optional 'rosbags' package")

from rosbags.rosbag1 import Writer as Writer1  # noqa: E402
from rosbags.rosbag2 import Writer as Writer2  # noqa: E402
from rosbags.typesys import Stores, get_typestore  # noqa: E402

from plugins.sensors.rosbag_log import MISSING_ROSBAGS, RosbagLogSensor  # noqa: E402

BEAMS = 181
RANGE_MAX = 20.0


@pytest.fixture(autouse=True)
def _quiet_logs() -> None:
    configure_logging(level="warning", stream=io.StringIO())


def _scan_msg(typestore: Any, i: int) -> Any:
    Header = typestore.types["std_msgs/msg/Header"]
    Time = typestore.types["builtin_interfaces/msg/Time"]
    LaserScan = typestore.types["sensor_msgs/msg/LaserScan"]
    ranges = np.full(BEAMS, 3.0, dtype=np.float32)
    ranges[0] = np.inf          # no return
    ranges[1] = 25.0            # beyond range_max: no return
    ranges[2] = 0.01            # below range_min: invalid
    ranges[3] = np.nan          # invalid
    ranges[90] = 0.3 + 0.1 * i  # something straight ahead
    stamp = Time(sec=100 + i, nanosec=500_000_000)
    if "seq" in Header.__dataclass_fields__:  # ROS 1 headers carry a sequence number
        header = Header(seq=i, stamp=stamp, frame_id="laser")
    else:
        header = Header(stamp=stamp, frame_id="laser")
    kwargs = dict(
        header=header,
        angle_min=-math.pi / 2, angle_max=math.pi / 2, angle_increment=math.pi / (BEAMS - 1),
        time_increment=0.0, scan_time=0.1, range_min=0.05, range_max=RANGE_MAX,
        ranges=ranges, intensities=np.zeros(0, dtype=np.float32),
    )
    return LaserScan(**kwargs)


def write_ros1(path: Path, count: int = 5) -> Path:
    typestore = get_typestore(Stores.ROS1_NOETIC)
    with Writer1(path) as writer:
        scan = writer.add_connection("/scan", "sensor_msgs/msg/LaserScan", typestore=typestore)
        other = writer.add_connection("/chatter", "std_msgs/msg/String", typestore=typestore)
        for i in range(count):
            msg = _scan_msg(typestore, i)
            writer.write(scan, (100 + i) * 10**9,
                         typestore.serialize_ros1(msg, "sensor_msgs/msg/LaserScan"))
            text = typestore.types["std_msgs/msg/String"](data="hi")
            writer.write(other, (100 + i) * 10**9,
                         typestore.serialize_ros1(text, "std_msgs/msg/String"))
    return path


def write_ros2(path: Path, count: int = 5, topics: tuple[str, ...] = ("/scan",)) -> Path:
    typestore = get_typestore(Stores.ROS2_HUMBLE)
    with Writer2(path, version=8) as writer:
        for k, topic in enumerate(topics):
            conn = writer.add_connection(topic, "sensor_msgs/msg/LaserScan",
                                         typestore=typestore)
            for i in range(count):
                msg = _scan_msg(typestore, i)
                writer.write(conn, (100 + i) * 10**9 + k,
                             typestore.serialize_cdr(msg, "sensor_msgs/msg/LaserScan"))
    return path


def _check_scans(sensor: RosbagLogSensor, count: int = 5) -> None:
    with sensor:
        scans = list(sensor.scans())
        meta = sensor.metadata
    assert len(scans) == count and sensor.malformed_lines == 0
    first = scans[0]
    assert first.beams == BEAMS and first.sensor == "/scan"
    assert first.stamp_s == pytest.approx(100.5)
    assert np.isinf(first.ranges_m[:2]).all() and np.isnan(first.ranges_m[2:4]).all()
    assert first.ranges_m[90] == pytest.approx(0.3)
    assert first.angles_rad[0] == pytest.approx(-math.pi / 2)
    assert first.angles_rad[-1] == pytest.approx(math.pi / 2, abs=1e-6)
    assert first.max_range_m == RANGE_MAX
    assert [s.stamp_s for s in scans] == pytest.approx([100.5 + i for i in range(count)])
    assert meta.beams == BEAMS and meta.fov_rad == pytest.approx(math.pi, abs=1e-6)
    assert meta.rate_hz == pytest.approx(1.0)


def test_ros1_bag(tmp_path: Path) -> None:
    _check_scans(RosbagLogSensor(path=write_ros1(tmp_path / "scans.bag")))


def test_ros2_bag_folder_and_its_db3(tmp_path: Path) -> None:
    folder = write_ros2(tmp_path / "bag2")
    _check_scans(RosbagLogSensor(path=folder))
    (db3,) = folder.glob("*.db3")
    _check_scans(RosbagLogSensor(path=db3))


def test_topic_selection(tmp_path: Path) -> None:
    folder = write_ros2(tmp_path / "two", count=3, topics=("/scan", "/rear_scan"))
    both = list(RosbagLogSensor(path=folder).scans())
    assert len(both) == 6 and {s.sensor for s in both} == {"/scan", "/rear_scan"}
    rear = list(RosbagLogSensor(path=folder, topic="/rear_scan").scans())
    assert len(rear) == 3 and {s.sensor for s in rear} == {"/rear_scan"}
    with pytest.raises(ConfigError, match="no sensor_msgs/LaserScan topic '/front'"):
        RosbagLogSensor(path=folder, topic="/front").open()


def test_bag_without_laser_scans(tmp_path: Path) -> None:
    typestore = get_typestore(Stores.ROS1_NOETIC)
    path = tmp_path / "chat.bag"
    with Writer1(path) as writer:
        conn = writer.add_connection("/chatter", "std_msgs/msg/String", typestore=typestore)
        writer.write(conn, 1, typestore.serialize_ros1(
            typestore.types["std_msgs/msg/String"](data="x"), "std_msgs/msg/String"))
    with pytest.raises(ConfigError, match=r"topics: /chatter"):
        RosbagLogSensor(path=path).open()


def test_unreadable_and_missing_bags(tmp_path: Path) -> None:
    junk = tmp_path / "junk.bag"
    junk.write_bytes(b"not a bag at all")
    with pytest.raises(ConfigError, match="cannot read bag"):
        RosbagLogSensor(path=junk).open()
    with pytest.raises(ConfigError, match="bag not found"):
        RosbagLogSensor(path=tmp_path / "none.bag").open()


def test_missing_rosbags_is_one_clear_line(tmp_path: Path,
                                           monkeypatch: pytest.MonkeyPatch) -> None:
    real_import = builtins.__import__

    def no_rosbags(name: str, *args: Any, **kwargs: Any) -> Any:
        if name.startswith("rosbags"):
            raise ImportError(name)
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_rosbags)
    path = tmp_path / "x.bag"
    path.write_bytes(b"")
    with pytest.raises(UserError) as info:
        RosbagLogSensor(path=path).open()
    assert str(info.value) == MISSING_ROSBAGS and "\n" not in str(info.value)
    assert info.value.exit_code == 2


def test_registered_as_rosbag() -> None:
    assert load_catalog().get("sensor", "rosbag") is RosbagLogSensor
