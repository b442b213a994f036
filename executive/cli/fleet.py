"""``ariadne server`` and ``ariadne robot``: the mission server and the robot process.

The lead mounts :func:`server` as ``ariadne server`` and :func:`robot` as ``ariadne robot``
(the executive on a simulated or real robot speaking VDA 5050, see
:mod:`executive.fleet.robot`).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from executive.errors import ConfigError, UserError
from executive.paths import is_dir

if TYPE_CHECKING:
    from executive.fleet.bus import BrokerAuth
    from executive.fleet.hardware import HardwareConfig
    from executive.missions.library import MissionLibrary


# The broker login options of `server` and `robot` (see executive.fleet.bus.BrokerAuth).
MqttCredentialsOption = Annotated[Path | None, typer.Option(
    "--mqtt-credentials", help="File with the broker username (line 1) and password "
                               "(line 2); default: $ARIADNE_MQTT_USERNAME and "
                               "$ARIADNE_MQTT_PASSWORD.")]
MqttCaOption = Annotated[Path | None, typer.Option(
    "--mqtt-ca", help="CA certificate that signed the broker's (mqtts://).")]
MqttCertOption = Annotated[Path | None, typer.Option(
    "--mqtt-cert", help="Client certificate, for a broker that asks for one.")]
MqttKeyOption = Annotated[Path | None, typer.Option(
    "--mqtt-key", help="The client certificate's private key.")]


def _schedules(folder: Path | None) -> list:
    from executive.missions.schedules import is_schedule, load_schedule

    if folder is None:
        return []
    if not is_dir(folder):
        raise ConfigError("schedules folder does not exist", path=folder)
    return [load_schedule(p) for p in sorted(folder.glob("*.yaml")) if is_schedule(p)]


def server(
    db: Annotated[Path, typer.Option("--db", help="SQLite job database (created if missing).")],
    port: Annotated[int, typer.Option("--port", help="HTTP port on the host.")],
    broker: Annotated[str | None, typer.Option(
        "--broker", help="MQTT broker mqtt://host:port (mqtts:// for TLS); without it, the "
                         "in-process bus.")] = None,
    token: Annotated[str | None, typer.Option(
        "--token", help="Bearer token for writes (default: $ARIADNE_TOKEN, else random, "
                        "printed once).")] = None,
    building: Annotated[Path, typer.Option("--building", help="Building folder.")] = Path(
        "buildings/robobench"),
    host: Annotated[str, typer.Option("--host", help="HTTP address to bind.")] = "127.0.0.1",
    schedules: Annotated[Path | None, typer.Option(
        "--schedules", help="Folder of schedule files (default missions/schedules if it "
                            "exists).")] = None,
    timezone: Annotated[str, typer.Option("--timezone", help="Time zone of the schedules.")
                        ] = "Europe/Berlin",
    grace_s: Annotated[float, typer.Option(
        "--grace-s", help="A run missed while the server was down is made at start-up if "
                          "at most this old.")] = 900.0,
    sim_robots: Annotated[int | None, typer.Option(
        "--sim-robots", help="Simulated robots of the embedded fleet (in-process bus only; "
                             "default 3).")] = None,
    scheduler: Annotated[str, typer.Option("--scheduler", help="Job scheduler plugin.")
                         ] = "shortest-remain",
    robot_timeout_s: Annotated[float, typer.Option(
        "--robot-timeout-s", help="A robot silent this long gives its job back.")] = 30.0,
    missions: Annotated[list[Path] | None, typer.Option(
        "--missions", help="A folder of your own missions (repeatable; searched before "
                           "the shipped missions/, which are always there).")] = None,
    delivery_mission: Annotated[str, typer.Option(
        "--delivery-mission", help="The mission every pickup-and-delivery job runs.")
                                ] = "deliver.yaml",
    mqtt_credentials: MqttCredentialsOption = None,
    mqtt_ca: MqttCaOption = None,
    mqtt_cert: MqttCertOption = None,
    mqtt_key: MqttKeyOption = None,
    admit: Annotated[list[str] | None, typer.Option(
        "--admit", help="Send orders only to these robots, MANUFACTURER/SERIAL "
                        "(repeatable; more through POST /api/robots/M/S/admit); default: "
                        "every robot seen.")] = None,
) -> None:
    """Run the mission server: jobs in SQLite, HTTP API and web pages, dispatch over a bus."""
    from executive.fleet.server import FleetServer, make_bus, new_token, serve
    from executive.spatialdb import load_building

    if not 0 < port < 65536:
        raise UserError(f"--port {port} is not a TCP port")
    if schedules is None and Path("missions/schedules").is_dir():
        schedules = Path("missions/schedules")
    write_token = token or os.environ.get("ARIADNE_TOKEN") or None
    if write_token is None:
        write_token = new_token()
        typer.echo(f"ariadne server: write token {write_token}", err=True)
    library = _library(missions)
    loaded = load_building(building)
    bus = make_bus(broker, auth=_broker_auth(broker, mqtt_credentials, mqtt_ca, mqtt_cert,
                                             mqtt_key))
    embedded = None
    if broker is None and (3 if sim_robots is None else sim_robots) > 0:
        from executive.pluginmanager import load_catalog
        from executive.simulation.embedded import EmbeddedFleet

        embedded = EmbeddedFleet(building=loaded, bus=bus, catalog=load_catalog(),
                                 library=library, count=3 if sim_robots is None else sim_robots)
    admitted = None if admit is None else [_robot_id(text, "--admit") for text in admit]
    fleet = FleetServer(
        db=db, building=loaded, bus=bus, token=write_token, scheduler=scheduler,
        schedules=_schedules(schedules), timezone=timezone, grace_s=grace_s,
        robot_timeout_s=robot_timeout_s, library=library, delivery_mission=delivery_mission,
        embedded=embedded, admit=admitted)
    transport = f"mqtt {broker}" if broker else "in-process bus"
    typer.echo(f"ariadne server: http://{host}:{port}/ ({transport})", err=True)
    serve(fleet, host=host, port=port)


def _robot_id(text: str, option: str) -> tuple[str, str]:
    """``MANUFACTURER/SERIAL`` as a pair; UserError naming ``option`` otherwise."""
    manufacturer, _, serial = text.partition("/")
    if not manufacturer or not serial or "/" in serial:
        raise UserError(f"{option} {text!r} is not MANUFACTURER/SERIAL")
    return manufacturer, serial


def _broker_auth(broker: str | None, credentials: Path | None, ca: Path | None,
                 cert: Path | None, key: Path | None) -> BrokerAuth | None:
    """The broker login of the ``--mqtt-*`` options (or the environment)."""
    from executive.fleet.bus import BrokerAuth

    if broker is None:
        if any(o is not None for o in (credentials, ca, cert, key)):
            raise UserError("--mqtt-credentials, --mqtt-ca, --mqtt-cert and --mqtt-key need "
                            "--broker")
        return None
    return BrokerAuth.load(credentials=credentials, ca_file=ca, cert_file=cert, key_file=key)


def _library(folders: list[Path] | None) -> MissionLibrary:
    """The mission library of ``--missions`` folders (searched before the shipped ones)."""
    from executive.missions.library import MissionLibrary

    for folder in folders or ():
        if not is_dir(folder):
            raise ConfigError("missions folder does not exist", path=folder)
    return MissionLibrary(folders or ())


def robot(
    sim: Annotated[bool, typer.Option("--sim", help="Run on a simulated robot in the "
                                      "simulated building.")] = False,
    scanner: Annotated[str | None, typer.Option(
        "--scanner", help="Real hardware: the SICK LMS serial port, e.g. /dev/ttyUSB0.")] = None,
    drive: Annotated[str | None, typer.Option(
        "--drive", help="Real hardware: the drive plugin (register_drives).")] = None,
    serial: Annotated[str, typer.Option("--serial", help="VDA 5050 serial number.")] = "r1",
    broker: Annotated[str | None, typer.Option(
        "--broker", help="mqtt://host:port (mqtts:// for TLS)")] = None,
    building: Annotated[Path, typer.Option("--building", help="Building folder.")] = Path(
        "buildings/robobench"),
    start: Annotated[str, typer.Option(
        "--start", help="The place the robot starts at (or 'charger').")
                     ] = "charger",
    speed: Annotated[float, typer.Option(
        "--speed", help="Simulation: simulated seconds per wall second.")] = 1.0,
    battery: Annotated[float, typer.Option(
        "--battery", help="Simulation: battery charge at the start, 0..1.")] = 1.0,
    people: Annotated[int, typer.Option(
        "--people", help="Simulation: people walking on each floor.")] = 0,
    seed: Annotated[int, typer.Option("--seed", help="Simulation: random seed.")] = 0,
    manufacturer: Annotated[str, typer.Option(
        "--manufacturer", help="VDA 5050 manufacturer (topic part).")] = "ariadne",
    state_rate_hz: Annotated[float, typer.Option(
        "--state-rate-hz", help="state / visualization messages per wall second.")] = 2.0,
    rear_scanner: Annotated[str | None, typer.Option(
        "--rear-scanner", help="Real hardware: the rear SICK LMS serial port.")] = None,
    drive_port: Annotated[str | None, typer.Option(
        "--drive-port", help="Real hardware: the motor controller's serial port.")] = None,
    drive_baud: Annotated[int | None, typer.Option(
        "--drive-baud", help="Real hardware: the motor controller's baud rate.")] = None,
    robot_config: Annotated[Path | None, typer.Option(
        "--robot-config", help="Real hardware: robot config YAML (drive:, scanner:, "
                               "front_mount:, rear_mount:).")] = None,
    drive_option: Annotated[list[str] | None, typer.Option(
        "--drive-option", help="Real hardware: a drive option KEY=VALUE (repeatable; "
                               "overrides the robot config).")] = None,
    missions: Annotated[list[Path] | None, typer.Option(
        "--missions", help="A folder of your own missions (repeatable; searched before "
                           "the shipped missions/, which are always there).")] = None,
    mqtt_credentials: MqttCredentialsOption = None,
    mqtt_ca: MqttCaOption = None,
    mqtt_cert: MqttCertOption = None,
    mqtt_key: MqttKeyOption = None,
) -> None:
    """Run the executive on a robot speaking VDA 5050 over MQTT (--sim or --scanner PORT)."""
    import signal
    import threading

    from executive.errors import SensorError
    from executive.fleet.bus import MqttBus
    from executive.fleet.hardware import hardware_robot_process
    from executive.pluginmanager import load_catalog
    from executive.spatialdb import load_building

    if broker is None:
        raise UserError("ariadne robot needs --broker mqtt://host:port")
    if sim == (scanner is not None):
        raise UserError("ariadne robot needs exactly one of --sim and --scanner PORT")
    if not speed > 0:
        raise UserError(f"--speed {speed} must be positive")
    if not 0.0 <= battery <= 1.0:
        raise UserError(f"--battery {battery} is not a fraction in 0..1")
    hardware = None
    if sim:
        if rear_scanner or drive_port or drive_baud or robot_config or drive_option:
            raise UserError("--rear-scanner, --drive-port, --drive-baud, --robot-config and "
                            "--drive-option are for real hardware (--scanner PORT)")
    else:
        hardware = _hardware_config(robot_config, drive_port, drive_baud, drive_option or [])
    if not 0.5 <= state_rate_hz <= 10.0:
        raise UserError(f"--state-rate-hz {state_rate_hz} is outside 0.5..10")
    bus = MqttBus(broker, client_id=f"ariadne-robot-{manufacturer}-{serial}",
                  auth=_broker_auth(broker, mqtt_credentials, mqtt_ca, mqtt_cert, mqtt_key))
    library = _library(missions)
    catalog = load_catalog()
    loaded = load_building(building)
    between = None
    try:
        if sim:
            from executive.simulation.fleet import sim_robot_process

            simulated = sim_robot_process(
                serial=serial, bus=bus, building=loaded, catalog=catalog, library=library,
                start=start, battery=battery, seed=seed, people_per_floor=people,
                speed=speed, manufacturer=manufacturer, state_rate_hz=state_rate_hz)
            process, between = simulated.process, simulated.step
        else:
            process = hardware_robot_process(
                serial=serial, bus=bus, building=loaded, catalog=catalog, library=library,
                scanner=str(scanner), rear_scanner=rear_scanner, drive=drive,
                config=hardware, start=start, manufacturer=manufacturer,
                state_rate_hz=state_rate_hz)
    except SensorError as error:  # a port missing, a device silent: the user's setup
        raise UserError(str(error)) from None
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    typer.echo(f"ariadne robot {serial}: mqtt {broker} ({'sim' if sim else scanner}, "
               f"speed {speed:g})", err=True)
    try:
        process.run_forever(stop, between=between)
    except (ConnectionError, SensorError) as error:
        raise UserError(str(error)) from None
    except KeyboardInterrupt:
        pass
    finally:
        if bus.connected:
            process.disconnect()
        process.close()


def _hardware_config(path: Path | None, port: str | None, baud: int | None,
                     options: list[str]) -> HardwareConfig:
    """The robot config of ``path`` with the drive options given on the command line."""
    import yaml

    from executive.fleet.hardware import HardwareConfig, load_hardware_config

    config = load_hardware_config(path) if path is not None else HardwareConfig()
    extra: dict[str, object] = {}
    for item in options:
        key, sep, text = item.partition("=")
        if not sep or not key.strip():
            raise UserError(f"--drive-option {item!r} is not KEY=VALUE")
        try:
            extra[key.strip()] = yaml.safe_load(text)
        except yaml.YAMLError:
            extra[key.strip()] = text
    return config.with_drive(**extra, port=port, baud=baud)


def broker_logins(
    folder: Annotated[Path, typer.Argument(help="Folder for the password file, the ACL and "
                                                "one credentials file per user.")],
    robot: Annotated[list[str], typer.Option(
        "--robot", help="A robot as MANUFACTURER/SERIAL (repeatable).")],
) -> None:
    """Write Mosquitto logins for a fleet: a user per robot, limited by an ACL to its own
    topics, one for the server and one for the door and elevator controllers."""
    from executive.fleet.mosquitto import write_fleet_logins

    logins = write_fleet_logins(folder, [_robot_id(text, "--robot") for text in robot])
    typer.echo(f"password_file {logins.password_file}\nacl_file {logins.acl_file}")
    for user, path in sorted(logins.credentials.items()):
        typer.echo(f"{user}: --mqtt-credentials {path}")
