"""Base classes for mission leaf behaviours that talk to the robot through the context.

:class:`ContextBehaviour` is a py_trees Behaviour that reads the :class:`RobotContext` from
the blackboard key ``context`` (in its namespace) and resolves ``$blackboard.KEY`` parameter
values when it ticks. :class:`ContextBehaviourType` is the matching
:class:`executive.interfaces.BehaviourType`: it names the parameters dataclass and the
behaviour class, and ``build`` makes one node. Third-party behaviours may derive from
these or implement the registry protocol themselves (see :mod:`executive.missions.registry`).
"""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar

import py_trees
import structlog
from py_trees.common import Access, Status

from executive.context import RobotContext
from executive.interfaces import BehaviourType
from executive.missions.model import BlackboardRef

log = structlog.get_logger()

CONTEXT_KEY = "context"


class ContextBehaviour(py_trees.behaviour.Behaviour):
    """A leaf that reads the robot context from the blackboard.

    Blackboard keys: ``context`` (read), plus every key a ``$blackboard.KEY`` parameter
    names (read). ``update()`` must never block: poll, return RUNNING, come back next tick.
    """

    def __init__(self, name: str, params: Any, *, namespace: str = "/") -> None:
        super().__init__(name=name)
        self.params = params
        self.blackboard = self.attach_blackboard_client(name=name, namespace=namespace)
        self.blackboard.register_key(CONTEXT_KEY, access=Access.READ)
        for f in dataclasses.fields(params):
            value = getattr(params, f.name)
            if isinstance(value, BlackboardRef):
                self.blackboard.register_key(value.key, access=Access.READ)

    @property
    def ctx(self) -> RobotContext:
        """The robot context on the blackboard."""
        return self.blackboard.get(CONTEXT_KEY)  # type: ignore[no-any-return]

    def value(self, field: str) -> Any:
        """Parameter ``field``, a ``$blackboard.KEY`` reference read now."""
        value = getattr(self.params, field)
        if isinstance(value, BlackboardRef):
            return self.blackboard.get(value.key)
        return value

    def fail(self, event: str, **data: Any) -> Status:
        """Log an expected failure (door closed, no path) once and return FAILURE."""
        log.info(event, layer="executive", robot=self.ctx.robot, behaviour=self.name, **data)
        self.feedback_message = event
        return Status.FAILURE


class ContextBehaviourType(BehaviourType):
    """A leaf behaviour type built from ``parameters`` and ``behaviour`` class attributes."""

    parameters: ClassVar[type]
    behaviour: ClassVar[type[ContextBehaviour]]

    def build(
        self, params: Any, *, name: str, namespace: str = "/"
    ) -> py_trees.behaviour.Behaviour:
        """One node of this type with ``params`` (an instance of ``parameters``)."""
        return self.behaviour(name, params, namespace=namespace)
