"""Loads mission YAML safely and reports every problem of a file as ``FILE:LINE:COL: message``.

The file is composed by :func:`executive.yamlfile.read_yaml_file` (the one YAML front door,
which also enforces the size, depth, alias and other limits), never constructed as a whole,
so each node keeps its line and column and no tag can run code: any tag other than the
plain YAML scalars, lists and mappings (``!!python/object`` included) is refused. The
node tree is then checked against the mission schema (see ``docs/executive.md``) and the
behaviour registry; all problems are collected and raised together as
:class:`executive.errors.ConfigErrors`.
"""

from __future__ import annotations

import math
import os
import re
import typing
from pathlib import Path
from typing import Any

import yaml
from yaml.nodes import MappingNode, ScalarNode, SequenceNode
from yaml.nodes import Node as YamlNode

from executive.errors import ConfigError, ConfigErrors, SourceLocation
from executive.missions.build import bound_value_errors
from executive.missions.model import (
    COMPOSITES,
    DECORATORS,
    PARALLEL_POLICIES,
    PARAMETER_TYPES,
    BlackboardRef,
    Mission,
    MissionParameter,
    Node,
    ParamRef,
)
from executive.missions.registry import (
    BehaviourRegistry,
    annotation_accepts,
    check_value,
    type_text,
)
from executive.paths import is_file
from executive.yamlfile import paused_gc, read_yaml_file

_STR_TAG = "tag:yaml.org,2002:str"
_REF = re.compile(r"^\$([A-Za-z_][A-Za-z0-9_]*)$")
_BB_REF = re.compile(r"^\$blackboard\.([A-Za-z_][A-Za-z0-9_./]*)$")
_IDENT = re.compile(r"^[a-z_][a-z0-9_]*$")
TOP_LEVEL_KEYS = ("name", "description", "parameters", "dispatch", "tree")

#: Options each composite / decorator / structural node accepts: name -> required.
NODE_OPTIONS: dict[str, dict[str, bool]] = {
    "sequence": {"children": True, "memory": False},
    "selector": {"children": True, "memory": False},
    "parallel": {"children": True, "policy": False, "synchronise": False},
    "retry": {"child": True, "attempts": True},
    "timeout": {"child": True, "timeout_s": True},
    "repeat": {"child": True, "times": True},
    "until": {"child": True, "status": False},
    "inverter": {"child": True},
    "run_once": {"child": True},
    "guard": {"child": True, "condition": True},
    "for_each": {"child": True, "items": True, "as": True},
    "include": {"file": True, "parameters": False},
}


def _loc(path: str, node: YamlNode) -> SourceLocation:
    return SourceLocation(path, node.start_mark.line + 1, node.start_mark.column + 1)


def _value_node(node: YamlNode | None, key: str) -> YamlNode | None:
    """The value node of ``key`` in a mapping node (``None`` if absent or not a mapping)."""
    if not isinstance(node, MappingNode):
        return None
    for key_node, value_node in node.value:
        if isinstance(key_node, ScalarNode) and key_node.value == key:
            return value_node
    return None


def blackboard_keys() -> frozenset[str]:
    """The documented blackboard keys a ``$blackboard.KEY`` reference may name."""
    from executive.missions.behaviour import BLACKBOARD_KEYS

    return frozenset(BLACKBOARD_KEYS)


class _FileLoader:
    """Loads one mission file (and, recursively, its includes) collecting errors."""

    def __init__(self, registry: BehaviourRegistry, errors: list[ConfigError]) -> None:
        self.registry = registry
        self.errors = errors
        self._constructor = yaml.SafeLoader("")
        self._bb_keys = blackboard_keys()

    # ------------------------------------------------------------------ helpers

    def err(self, path: str, node: YamlNode | None, message: str) -> None:
        if node is None:
            self.errors.append(ConfigError(message, path=path))
        else:
            self.errors.append(ConfigError(message, path=path, line=node.start_mark.line + 1,
                                           column=node.start_mark.column + 1))

    def scalar(self, node: YamlNode) -> Any:
        """A scalar node's value (a string as it is; others through the safe constructor)."""
        if node.tag == _STR_TAG:
            return node.value  # what the constructor returns, at a tenth of the cost
        return self._constructor.construct_object(node, deep=True)

    def plain(self, node: YamlNode) -> Any:
        """A node as a plain value (scalars, lists of them, mappings as dicts)."""
        if isinstance(node, ScalarNode):
            return self.scalar(node)
        if isinstance(node, SequenceNode):
            return [self.plain(n) for n in node.value]
        return {self.scalar(k): self.plain(v) for k, v in node.value}

    def mapping(self, path: str, node: YamlNode, what: str) -> dict[str, tuple[YamlNode, YamlNode]]:
        """A mapping node as ``{key: (key_node, value_node)}``; duplicates are errors."""
        out: dict[str, tuple[YamlNode, YamlNode]] = {}
        if not isinstance(node, MappingNode):
            self.err(path, node, f"{what} must be a mapping")
            return out
        for key_node, value_node in node.value:
            key = self.scalar(key_node) if isinstance(key_node, ScalarNode) else None
            if not isinstance(key, str):
                self.err(path, key_node, f"{what} keys must be strings")
                continue
            if key in out:
                first = out[key][0].start_mark.line + 1
                self.err(path, key_node, f"duplicate key {key!r} (first on line {first})")
                continue
            out[key] = (key_node, value_node)
        return out

    # ------------------------------------------------------------------ files

    def load(self, path: Path, stack: tuple[Path, ...] = (), shown: str | None = None
             ) -> Mission | None:
        """The mission in ``path`` (``None`` after errors), its includes loaded too."""
        with paused_gc():
            return self._load(path, stack, shown)

    def _load(self, path: Path, stack: tuple[Path, ...], shown: str | None) -> Mission | None:
        shown = shown or str(path)
        try:
            root = read_yaml_file(path, shown=shown)
        except OSError as exc:
            self.errors.append(ConfigError(f"cannot read mission file: {exc.strerror}",
                                           path=shown))
            return None
        except ConfigError as exc:
            self.errors.append(exc)
            return None
        if root is None:
            self.errors.append(ConfigError("mission file is empty", path=shown, line=1,
                                           column=1))
            return None
        if not isinstance(root, MappingNode):
            self.err(shown, root, "a mission file must be a mapping with name, parameters "
                     "and tree")
            return None
        top = self.mapping(shown, root, "a mission file")
        for key, (key_node, _) in top.items():
            if key not in TOP_LEVEL_KEYS:
                self.err(shown, key_node, f"unknown mission key {key!r}; known: "
                         + ", ".join(TOP_LEVEL_KEYS))
        name = self._top_string(shown, root, top, "name", required=True)
        description = self._top_string(shown, root, top, "description", required=False)
        parameters = self._parameters(shown, top.get("parameters"))
        scope = {p.name: PARAMETER_TYPES[p.type] for p in parameters.values()}
        tree: Node | None = None
        if "tree" not in top:
            self.err(shown, root, "mission has no 'tree:'")
        else:
            names: dict[str, YamlNode] = {}
            tree = self.node(shown, top["tree"][1], scope, names, stack + (path.resolve(),))
        dispatch = None
        if "dispatch" in top:
            dispatch = self._dispatch(shown, top["dispatch"][1], parameters)
        if tree is None or name is None:
            return None
        mission = Mission(name, description or "", parameters, tree, shown, dispatch)
        defaults = mission.defaults()
        if len(defaults) == len(parameters) and not self.errors:
            # the defaults are values like any others: each behaviour checks them where a
            # $name passes them on, as it checks a literal (rounds: -1, timeout_s: -3)
            self.errors.extend(bound_value_errors(self.registry, mission, defaults))
        return mission

    def _dispatch(self, path: str, node: YamlNode,
                  parameters: dict[str, MissionParameter]) -> Any:
        from executive.missions.dispatch import parse_dispatch

        return parse_dispatch((node, self.plain(node)), where=lambda n: _loc(path, n),
                              node_of=_value_node, scope={p.name: p.type
                                                          for p in parameters.values()},
                              errors=self.errors)

    def _top_string(self, path: str, root: YamlNode, top: dict[str, tuple[YamlNode, YamlNode]],
                    key: str, *, required: bool) -> str | None:
        if key not in top:
            if required:
                self.err(path, root, f"mission has no '{key}:'")
            return None
        node = top[key][1]
        value = self.scalar(node) if isinstance(node, ScalarNode) else None
        if not isinstance(value, str) or not value:
            self.err(path, node, f"mission {key} must be a non-empty string")
            return None
        return value

    def _parameters(self, path: str,
                    entry: tuple[YamlNode, YamlNode] | None) -> dict[str, MissionParameter]:
        out: dict[str, MissionParameter] = {}
        if entry is None:
            return out
        node = entry[1]
        if isinstance(node, ScalarNode) and self.scalar(node) is None:
            return out
        for pname, (key_node, value_node) in self.mapping(path, node, "parameters").items():
            if not _IDENT.match(pname):
                self.err(path, key_node, f"parameter name {pname!r} must be snake_case")
                continue
            if pname == "blackboard":
                self.err(path, key_node, "parameter name 'blackboard' is reserved")
                continue
            decl = self.mapping(path, value_node, f"parameter {pname!r}")
            if not decl and not isinstance(value_node, MappingNode):
                continue
            for key, (k_node, _) in decl.items():
                if key not in ("type", "default", "doc"):
                    self.err(path, k_node, f"unknown key {key!r} in parameter {pname!r}; "
                             "known: type, default, doc")
            if "type" not in decl:
                self.err(path, value_node, f"parameter {pname!r} has no 'type:'")
                continue
            ptype = self.plain(decl["type"][1])
            if ptype not in PARAMETER_TYPES:
                self.err(path, decl["type"][1], f"unknown parameter type {ptype!r}; known: "
                         + ", ".join(PARAMETER_TYPES))
                continue
            doc = self.plain(decl["doc"][1]) if "doc" in decl else ""
            if "default" in decl:
                default = self.plain(decl["default"][1])
                why = check_value(default, PARAMETER_TYPES[ptype])
                if why is not None:
                    self.err(path, decl["default"][1],
                             f"default of parameter {pname!r} ({ptype}): {why}")
                    continue
                if isinstance(default, list):
                    default = tuple(default)
                out[pname] = MissionParameter(pname, ptype, default, False, str(doc),
                                              _loc(path, key_node))
            else:
                out[pname] = MissionParameter(pname, ptype, None, True, str(doc),
                                              _loc(path, key_node))
        return out

    # ------------------------------------------------------------------ nodes

    def node(self, path: str, ynode: YamlNode, scope: dict[str, Any],
             names: dict[str, YamlNode], stack: tuple[Path, ...]) -> Node | None:
        if not isinstance(ynode, MappingNode):
            self.err(path, ynode, "a tree node must be a mapping with a 'type:'")
            return None
        keys = self.mapping(path, ynode, "a tree node")
        if "type" not in keys:
            self.err(path, ynode, "tree node has no 'type:'")
            return None
        type_node = keys["type"][1]
        ntype = self.scalar(type_node) if isinstance(type_node, ScalarNode) else None
        if not isinstance(ntype, str):
            self.err(path, type_node, "'type:' must be a string")
            return None
        name = ntype
        if "name" in keys:
            name_node = keys["name"][1]
            given = self.scalar(name_node) if isinstance(name_node, ScalarNode) else None
            if not isinstance(given, str) or not given:
                self.err(path, name_node, "'name:' must be a non-empty string")
            elif given in names:
                first = names[given].start_mark.line + 1
                self.err(path, name_node, f"duplicate node name {given!r} (first on line "
                         f"{first})")
            else:
                names[given] = name_node
                name = given
        location = _loc(path, ynode)
        options = {k: v for k, v in keys.items() if k not in ("type", "name")}
        if ntype in NODE_OPTIONS:
            for key, (k_node, _) in options.items():
                if key not in NODE_OPTIONS[ntype]:
                    self.err(path, k_node, f"unknown option {key!r} for {ntype}; known: "
                             + ", ".join(NODE_OPTIONS[ntype]))
            for key, required in NODE_OPTIONS[ntype].items():
                if required and key not in options:
                    self.err(path, ynode, f"{ntype} needs '{key}:'")
                    return None
            if ntype in COMPOSITES:
                return self._composite(path, ntype, name, options, location, scope, names,
                                       stack)
            if ntype in DECORATORS:
                return self._decorator(path, ntype, name, options, location, scope, names,
                                       stack)
            if ntype == "for_each":
                return self._for_each(path, name, options, location, scope, names, stack)
            return self._include(path, name, options, location, scope, stack)
        return self._leaf(path, ntype, name, type_node, options, location, scope)

    def _children(self, path: str, ntype: str, entry: tuple[YamlNode, YamlNode],
                  scope: dict[str, Any], names: dict[str, YamlNode],
                  stack: tuple[Path, ...]) -> list[Node] | None:
        key_node, value = entry
        if not isinstance(value, SequenceNode):
            self.err(path, value, f"{ntype} 'children:' must be a list of nodes")
            return None
        if not value.value:
            self.err(path, key_node, f"{ntype} has no children")
            return None
        built = [self.node(path, child, scope, names, stack) for child in value.value]
        return [c for c in built if c is not None]

    def _composite(self, path: str, ntype: str, name: str,
                   options: dict[str, tuple[YamlNode, YamlNode]], location: SourceLocation,
                   scope: dict[str, Any], names: dict[str, YamlNode],
                   stack: tuple[Path, ...]) -> Node | None:
        args: dict[str, Any] = {"memory": ntype == "sequence"}
        for key in ("memory", "synchronise"):
            if key in options:
                value = self.plain(options[key][1])
                if not isinstance(value, bool):
                    self.err(path, options[key][1], f"{ntype} {key} must be true or false")
                args[key] = value
        if ntype == "parallel":
            args.setdefault("synchronise", True)
            policy = self.plain(options["policy"][1]) if "policy" in options else "success_on_all"
            if policy not in PARALLEL_POLICIES:
                self.err(path, options["policy"][1], f"unknown parallel policy {policy!r}; "
                         "known: " + ", ".join(PARALLEL_POLICIES))
            args["policy"] = policy
            args.pop("memory", None)
        children = self._children(path, ntype, options["children"], scope, names, stack)
        if children is None:
            return None
        return Node("composite", ntype, name, args, tuple(children), location)

    def _decorator(self, path: str, ntype: str, name: str,
                   options: dict[str, tuple[YamlNode, YamlNode]], location: SourceLocation,
                   scope: dict[str, Any], names: dict[str, YamlNode],
                   stack: tuple[Path, ...]) -> Node | None:
        args: dict[str, Any] = {}

        def number(key: str, kind: type, ok: Any, rule: str) -> None:
            node = options[key][1]
            value = self.plain(node)
            ref = _REF.match(value) if isinstance(value, str) else None
            if ref:  # $param: an int (or, for a float option, int/float) parameter
                ref_name = ref.group(1)
                if ref_name not in scope:
                    self._undefined(path, node, ref_name, scope)
                elif not annotation_accepts(kind, scope[ref_name]):
                    self.err(path, node, f"{ntype} {key} expects {type_text(kind)}, but "
                             f"${ref_name} is a {type_text(scope[ref_name])}")
                else:
                    args[key] = ParamRef(ref_name)
                return
            if (not isinstance(value, kind | int) or isinstance(value, bool)
                    or (kind is int and not isinstance(value, int)) or not ok(value)):
                self.err(path, node, f"{ntype} {key} must be {rule}, got {value!r}")
            else:
                args[key] = value

        if ntype == "retry":
            number("attempts", int, lambda v: v >= 1, "an integer >= 1")
        elif ntype == "timeout":
            number("timeout_s", float, lambda v: math.isfinite(v) and v > 0,
                   "a finite number of seconds > 0")
        elif ntype == "repeat":
            number("times", int, lambda v: v >= 1 or v == -1, "an integer >= 1 (or -1: forever)")
        elif ntype == "until":
            status = self.plain(options["status"][1]) if "status" in options else "success"
            if status not in ("success", "failure"):
                self.err(path, options["status"][1],
                         f"until status must be success or failure, got {status!r}")
            args["status"] = status
        children: list[Node] = []
        if ntype == "guard":
            cond = self.node(path, options["condition"][1], scope, names, stack)
            if cond is not None:
                children.append(cond)
        child_node = options["child"][1]
        if isinstance(child_node, SequenceNode):
            self.err(path, child_node, f"{ntype} takes one 'child:' (a mapping), not a list; "
                     "wrap several in a sequence")
            return None
        child = self.node(path, child_node, scope, names, stack)
        if child is None or (ntype == "guard" and not children):
            return None
        children.append(child)
        return Node("decorator", ntype, name, args, tuple(children), location)

    def _for_each(self, path: str, name: str, options: dict[str, tuple[YamlNode, YamlNode]],
                  location: SourceLocation, scope: dict[str, Any], names: dict[str, YamlNode],
                  stack: tuple[Path, ...]) -> Node | None:
        var_node = options["as"][1]
        var = self.plain(var_node)
        if not isinstance(var, str) or not _IDENT.match(var):
            self.err(path, var_node, f"for_each 'as:' must be a snake_case name, got {var!r}")
            return None
        if var in scope:
            self.err(path, var_node, f"for_each variable {var!r} hides a parameter of that name")
            return None
        items_node = options["items"][1]
        items = self.plain(items_node)
        element: Any = str
        if isinstance(items, str) and _REF.match(items):
            ref = _REF.match(items).group(1)  # type: ignore[union-attr]
            if ref not in scope:
                self._undefined(path, items_node, ref, scope)
                return None
            declared = scope[ref]
            if typing.get_origin(declared) is not tuple:
                self.err(path, items_node, f"for_each items ${ref} is a {type_text(declared)}, "
                         "not a list")
                return None
            element = typing.get_args(declared)[0]
            value: Any = ParamRef(ref)
        elif isinstance(items, list):
            if not items:
                self.err(path, items_node, "for_each items is an empty list")
                return None
            kinds = {type(i) for i in items}
            if len(kinds) != 1 or next(iter(kinds)) not in (str, int, float):
                self.err(path, items_node, "for_each items must be a list of strings or numbers")
                return None
            element = next(iter(kinds))
            value = tuple(items)
        else:
            self.err(path, items_node, "for_each items must be a list or a $parameter")
            return None
        inner = dict(scope)
        inner[var] = element
        child = self.node(path, options["child"][1], inner, names, stack)
        if child is None:
            return None
        return Node("for_each", "for_each", name, {"items": value, "as": var}, (child,),
                    location, arg_locations={"items": _loc(path, items_node)})

    def _include(self, path: str, name: str, options: dict[str, tuple[YamlNode, YamlNode]],
                 location: SourceLocation, scope: dict[str, Any],
                 stack: tuple[Path, ...]) -> Node | None:
        file_node = options["file"][1]
        target = self.plain(file_node)
        if not isinstance(target, str) or not target:
            self.err(path, file_node, "include 'file:' must be a path")
            return None
        full = (Path(path).parent / target).resolve()
        if full in stack:
            chain = " -> ".join(p.name for p in (*stack[stack.index(full):], full))
            self.err(path, file_node, f"include cycle: {chain}")
            return None
        if not is_file(full):
            self.err(path, file_node, f"included mission file {target!r} does not exist")
            return None
        before = len(self.errors)
        # shown as the user would write it: relative to the including file as that is shown
        sub = self.load(full, stack, os.path.normpath(Path(path).parent / target))
        if sub is None or len(self.errors) > before:
            cause = self.errors[before].message if len(self.errors) > before else "invalid"
            self.err(path, file_node, f"in included mission {target!r}: {cause}")
            return None
        bindings: dict[str, Any] = {}
        where: dict[str, SourceLocation] = {}
        if "parameters" in options:
            given = self.mapping(path, options["parameters"][1], "include parameters")
            for key, (k_node, v_node) in given.items():
                param = sub.parameters.get(key)
                if param is None:
                    self._unknown(path, k_node, key, list(sub.parameters),
                                  f"included mission {sub.name!r}")
                    continue
                value = self._value(path, v_node, PARAMETER_TYPES[param.type], scope,
                                    f"parameter {key!r} of {sub.name}")
                if value is not _INVALID:
                    bindings[key] = value
                    where[f"parameters.{key}"] = _loc(path, v_node)
        for param in sub.parameters.values():
            if param.required and param.name not in bindings:
                self.err(path, file_node, f"included mission {sub.name!r} needs parameter "
                         f"{param.name!r}")
        return Node("subtree", "include", name if name != "include" else sub.name,
                    {"file": target, "parameters": bindings}, (sub.tree,), location, sub,
                    arg_locations=where)

    def _leaf(self, path: str, ntype: str, name: str, type_node: YamlNode,
              options: dict[str, tuple[YamlNode, YamlNode]], location: SourceLocation,
              scope: dict[str, Any]) -> Node | None:
        spec = self.registry.get(ntype)
        if spec is None:
            close = self.registry.close_names(ntype)
            hint = f"; did you mean {' or '.join(repr(c) for c in close)}?" if close else ""
            self.err(path, type_node, f"unknown behaviour type {ntype!r}{hint}")
            return None
        args: dict[str, Any] = {}
        ok = True
        for key, (k_node, v_node) in options.items():
            param = spec.parameter(key)
            if param is None:
                self._unknown(path, k_node, key, [p.name for p in spec.parameters], ntype)
                ok = False
                continue
            value = self._value(path, v_node, param.annotation, scope, f"{ntype} {key}")
            if value is _INVALID:
                ok = False
            else:
                args[key] = value
        for param in spec.parameters:
            if param.required and param.name not in options:
                self.err(path, type_node, f"{ntype} needs parameter {param.name!r} "
                         f"({param.type_text})")
                ok = False
        if ok and hasattr(spec.cls, "check"):
            literal = {k: v for k, v in args.items()
                       if not isinstance(v, ParamRef | BlackboardRef)}
            for key, message in spec.cls.check(literal):
                where = options[key][1] if key in options else type_node
                self.err(path, where, f"{ntype} {key}: {message}")
                ok = False
        if not ok:
            return None
        return Node("leaf", ntype, name, args, (), location,
                    arg_locations={k: _loc(path, options[k][1]) for k in args})

    def _value(self, path: str, node: YamlNode, annotation: Any, scope: dict[str, Any],
               what: str) -> Any:
        value = self.plain(node)
        if isinstance(value, str) and value.startswith("$"):
            bb = _BB_REF.match(value)
            if bb:
                key = bb.group(1)
                if key not in self._bb_keys:
                    self.err(path, node, f"undefined blackboard key {key!r} in {value!r}; "
                             "known: " + ", ".join(sorted(self._bb_keys)))
                    return _INVALID
                return BlackboardRef(key)
            ref = _REF.match(value)
            if not ref:
                self.err(path, node, f"bad reference {value!r}: use $name or "
                         "$blackboard.KEY")
                return _INVALID
            ref_name = ref.group(1)
            if ref_name not in scope:
                self._undefined(path, node, ref_name, scope)
                return _INVALID
            if not annotation_accepts(annotation, scope[ref_name]):
                self.err(path, node, f"{what} expects {type_text(annotation)}, but ${ref_name} "
                         f"is a {type_text(scope[ref_name])}")
                return _INVALID
            return ParamRef(ref_name)
        why = check_value(value, annotation)
        if why is not None:
            self.err(path, node, f"{what}: {why}")
            return _INVALID
        return tuple(value) if isinstance(value, list) else value

    def _undefined(self, path: str, node: YamlNode, ref: str, scope: dict[str, Any]) -> None:
        import difflib

        close = difflib.get_close_matches(ref, list(scope), n=2, cutoff=0.6)
        hint = f"; did you mean {' or '.join('$' + c for c in close)}?" if close else ""
        self.err(path, node, f"undefined reference ${ref}{hint}")

    def _unknown(self, path: str, node: YamlNode, key: str, known: list[str], what: str) -> None:
        import difflib

        close = difflib.get_close_matches(key, known, n=2, cutoff=0.6)
        hint = (f"; did you mean {' or '.join(repr(c) for c in close)}?" if close
                else f"; known: {', '.join(known) or 'none'}")
        self.err(path, node, f"unknown parameter {key!r} for {what}{hint}")


_INVALID = object()


def unique_errors(errors: list[ConfigError]) -> list[ConfigError]:
    """``errors`` without repeats: one per (real file, line, column, message), first kept.

    A file included twice, or checked itself and through an include, reports each of its
    problems once, under the path as first shown.
    """
    seen: set[tuple[str, int | None, int | None, str]] = set()
    out = []
    for error in errors:
        loc = error.location
        key = (os.path.realpath(loc.path), loc.line, loc.column, error.message)
        if key not in seen:
            seen.add(key)
            out.append(error)
    return out


def check_mission(path: str | Path, *, registry: BehaviourRegistry | None = None
                  ) -> list[ConfigError]:
    """Every problem of the mission file at ``path`` (empty when it is valid), each once."""
    errors: list[ConfigError] = []
    _FileLoader(registry or BehaviourRegistry.from_catalog(), errors).load(Path(path))
    return unique_errors(errors)


def load_mission(path: str | Path, *, registry: BehaviourRegistry | None = None) -> Mission:
    """Load and validate a mission file; raise ConfigErrors listing every problem."""
    errors: list[ConfigError] = []
    mission = _FileLoader(registry or BehaviourRegistry.from_catalog(), errors).load(Path(path))
    if errors or mission is None:
        raise ConfigErrors(unique_errors(errors)
                           or [ConfigError("invalid mission", path=str(path))])
    return mission
