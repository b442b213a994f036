"""The executive cycle: layer I -> II -> III -> IV -> tick the mission tree -> navigator.

:class:`Executive` is robot-independent: the simulator, the robot process and the tests all
call ``step(scans, now_s)`` once per scan cycle. Every layer's output goes onto the py_trees
blackboard (in the executive's namespace) under the keys of :data:`BLACKBOARD_KEYS`, where
behaviours (and ``$blackboard.KEY`` mission references) read them.

Layer III runs a :class:`~executive.interfaces.Matcher` from the catalog (by default
``dead_reckoning``, which corrects nothing, until the fuzzy matcher lands); a correction with
positive confidence is applied to the estimated corridor position.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import py_trees
import structlog
from py_trees.common import Access, Status

from executive.context import RobotContext
from executive.datalayer import DataLayer
from executive.datatypes import Features, MotionCommand, PoseCorrection, Scan, ZoneState
from executive.navigator import FuzzyNavigator
from executive.pluginmanager import PluginCatalog, load_catalog

log = structlog.get_logger()

#: Blackboard keys written every cycle (relative to the executive's namespace), with what
#: they hold. ``$blackboard.KEY`` in a mission may name any of them.
BLACKBOARD_KEYS: dict[str, str] = {
    "context": "RobotContext: clock, building, devices, machines, state, target, events",
    "now_s": "float: the cycle's time on the context clock (s)",
    "scans": "tuple[Scan, ...]: the raw scans of this cycle (layer I input)",
    "processed_scan": "ProcessedScan: robot-frame points and zone verdict (layer I)",
    "zone_verdict": "ZoneVerdict: free / warning / protection with the speed limit (layer I)",
    "features": "Features: corridor width, orientations, landmarks, obstacles (layer II)",
    "pose_correction": "PoseCorrection: matches and the correction applied (layer III)",
    "pose": "Pose: the estimated pose after layer III",
    "corridor": "int | None: the corridor the robot is in",
    "along_m": "float: the estimated distance along that corridor (m)",
    "floor": "int: the level index",
    "battery_fraction": "float: battery charge in [0, 1]",
    "payload": "str | None: what the robot carries",
    "advice": "tuple[FuzzyStateVariable, ...]: the navigation advice in force (layer IV)",
    "target": "NavigationTarget: what the navigator follows",
    "modes": "dict[str, str]: the state of every mode machine",
    "command": "MotionCommand: the navigator's output of the previous cycle",
    "tree_status": "str: the mission tree's status after the previous tick",
}


class Executive:
    """One robot's executive: data layer, extractor, matcher, mission tree, navigator.

    ``tree`` is a built py_trees tree (see :func:`executive.missions.build.build_tree`, with
    the same ``namespace``); ``extractor`` / ``matcher`` are catalog names (or instances).
    """

    def __init__(
        self,
        *,
        context: RobotContext,
        tree: py_trees.behaviour.Behaviour,
        data_layer: DataLayer | None = None,
        extractor: str | Any = "roco",
        matcher: str | Any = "dead_reckoning",
        navigator: FuzzyNavigator | None = None,
        namespace: str = "/",
        catalog: PluginCatalog | None = None,
    ) -> None:
        catalog = catalog if catalog is not None or not (
            isinstance(extractor, str) or isinstance(matcher, str)) else load_catalog()
        self.context = context
        self.tree = tree
        self.data_layer = data_layer or DataLayer()
        self.extractor = (catalog.get("feature_extractor", extractor)()  # type: ignore[union-attr]
                          if isinstance(extractor, str) else extractor)
        self.matcher = (catalog.get("matcher", matcher)()  # type: ignore[union-attr]
                        if isinstance(matcher, str) else matcher)
        self.navigator = navigator or FuzzyNavigator()
        self.blackboard = py_trees.blackboard.Client(name=f"executive:{context.robot}",
                                                     namespace=namespace)
        for key in BLACKBOARD_KEYS:
            self.blackboard.register_key(key, access=Access.WRITE)
        self.blackboard.set("context", context, overwrite=True)
        self.blackboard.set("command", MotionCommand(0.0, 0.0), overwrite=True)
        self.blackboard.set("tree_status", str(Status.INVALID.value), overwrite=True)
        self._features: Features | None = None
        self.cycles = 0
        self.command = MotionCommand(0.0, 0.0)

    @property
    def status(self) -> Status:
        """The mission tree's status after the latest tick."""
        return self.tree.status

    def step(self, scans: Sequence[Scan], now_s: float) -> MotionCommand:
        """Run one cycle on this cycle's scans (one per scanner; may be empty)."""
        ctx, bb, state = self.context, self.blackboard, self.context.state
        bb.set("now_s", now_s, overwrite=True)
        bb.set("scans", tuple(scans), overwrite=True)
        # layer I
        if scans:
            processed = (self.data_layer.process(scans[0], now_s=now_s) if len(scans) == 1
                         else self.data_layer.process_merged(scans, now_s=now_s))
            verdict = processed.verdict
            # layer II
            features = self.extractor.extract(processed, previous=self._features)
            self._features = features
        else:
            processed, features = None, self._features
            verdict = self.data_layer.verdict_at(now_s)  # the watchdog: fail safe
        state.verdict, state.features = verdict, features
        bb.set("processed_scan", processed, overwrite=True)
        bb.set("zone_verdict", verdict, overwrite=True)
        bb.set("features", features, overwrite=True)
        # layer III
        correction = PoseCorrection()
        if features is not None:
            correction = self.matcher.match([features], features)
            if correction.confidence > 0.0 and (correction.corridor in (None, state.corridor)):
                state.along_m += correction.d_along_m
                state.lateral_m += correction.d_across_m
        bb.set("pose_correction", correction, overwrite=True)
        bb.set("pose", state.pose, overwrite=True)
        bb.set("corridor", state.corridor, overwrite=True)
        bb.set("along_m", state.along_m, overwrite=True)
        bb.set("floor", state.floor, overwrite=True)
        bb.set("battery_fraction", state.battery_fraction, overwrite=True)
        bb.set("payload", state.payload, overwrite=True)
        # layer IV: the behaviours plan; the advice in force is the target's
        bb.set("advice", ctx.target.advice, overwrite=True)
        # the mission
        self.tree.tick_once()
        bb.set("tree_status", str(self.tree.status.value), overwrite=True)
        bb.set("target", ctx.target, overwrite=True)
        # drive mode follows the zones: stop in protection, resume when free
        drive = ctx.machines.drive
        protection = verdict is not None and verdict.state == ZoneState.PROTECTION
        if protection:
            drive.fire("stop")
        elif (drive.state == "stopped" and ctx.target.active
              and not (ctx.state.line_seen and drive.fire("resume_line"))):
            drive.fire("resume")
        target = ctx.target
        to_go = (abs(target.along_m - state.along_m)
                 if target.corridor is not None and target.corridor == state.corridor
                 else math.inf)
        moving = target.active and drive.state in ("autonomous", "line_tracking")
        command = self.navigator.command(features, verdict, distance_to_go_m=to_go,
                                         advice=target.advice, now_s=now_s, active=moving)
        if drive.state == "line_tracking" and moving:
            command = MotionCommand(min(command.v_mps, 0.3), command.omega_radps, now_s,
                                    "line_tracking")
        bb.set("modes", ctx.machines.states(), overwrite=True)
        bb.set("command", command, overwrite=True)
        self.command = command
        self.cycles += 1
        return command
