"""BehaviorTree.CPP v4 XML: export a mission (so it opens in Groot2) and import it back.

Export writes ``<root BTCPP_format="4" main_tree_to_execute="MISSION">`` with one
``<BehaviorTree ID=...>`` per mission and per included mission (an include becomes a
``<SubTree ID=...>`` node whose attributes bind the subtree's parameters), and a
``<TreeNodesModel>`` declaring every leaf behaviour used (``<Action ID=...>`` with its
parameters as ``<input_port>``) and every mission's parameters (``<SubTree ID=...>`` ports with
their defaults), as Groot2 needs. Node mapping (ours -> BT.CPP v4):

==========================  =================================================================
``sequence`` (memory)       ``Sequence`` (resumes at the running child, restarts on failure)
``sequence memory: false``  ``ReactiveSequence``
``selector memory: true``   ``Fallback``
``selector`` (no memory)    ``ReactiveFallback``
``parallel``                ``Parallel success_count="-1"`` (all) or ``"1"`` (one),
                            ``failure_count="1"``
``retry attempts: N``       ``RetryUntilSuccessful num_attempts="N"``
``timeout timeout_s: T``    ``Timeout msec="T*1000"``
``repeat times: N``         ``Repeat num_cycles="N"``
``until`` (success)         ``RetryUntilSuccessful num_attempts="-1"``
``until status: failure``   ``ForceSuccess`` > ``KeepRunningUntilFailure``
``inverter``                ``Inverter``
``run_once``                ``RunOnce then_skip="false"``
``guard``                   ``ReactiveSequence`` [condition, child] (what it builds to)
``for_each``                ``LoopString`` / ``LoopInt`` / ``LoopDouble`` (``queue``, ``value``)
``include``                 ``SubTree ID="MISSION"`` with the parameter bindings as ports
leaf ``go_to`` ...          ``<go_to place="..."/>`` (parameters as ports)
==========================  =================================================================

Port values: literals as text (lists joined with ``;``, BT.CPP's vector syntax, booleans
``true``/``false``), ``$name`` as ``{name}`` (a blackboard entry of the (sub)tree),
``$blackboard.KEY`` as ``{@KEY}`` (the root blackboard). Not expressible, refused on export
with the node's location: ``parallel synchronise: false``, ``timeout_s: $param`` (BT.CPP's
``msec`` cannot scale a reference), a literal string that looks like ``{ref}``.

Import accepts that subset back (plus ``SequenceWithMemory`` and ``Action``/``Condition``
``ID=`` elements) when every leaf is a known behaviour type, and writes one YAML mission per
``BehaviorTree`` (the main one to the output path, subtrees beside it as ``ID.yaml``). Anything
else is a :class:`ConfigError` at the element's line and column. Lossy by design: a guard
comes back as a memoryless sequence (it builds to the same tree), ``place``/``time``
parameters come back as ``str``.
"""

from __future__ import annotations

import difflib
import typing
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from xml.parsers import expat

import yaml

from executive.errors import ConfigError, ConfigErrors, UserError
from executive.missions.model import (
    PARAMETER_TYPES,
    BlackboardRef,
    Mission,
    Node,
    ParamRef,
)
from executive.missions.registry import BehaviourRegistry

BTCPP_FORMAT = "4"

#: Our mission parameter types -> the type text written in TreeNodesModel ports.
CPP_TYPES: dict[str, str] = {
    "str": "std::string",
    "place": "std::string",
    "time": "std::string",
    "int": "int",
    "float": "double",
    "bool": "bool",
    "list[str]": "std::vector<std::string>",
    "list[place]": "std::vector<std::string>",
    "list[int]": "std::vector<int>",
    "list[float]": "std::vector<double>",
}
_FROM_CPP: dict[str, str] = {
    "std::string": "str", "int": "int", "double": "float", "bool": "bool",
    "std::vector<std::string>": "list[str]", "std::vector<int>": "list[int]",
    "std::vector<double>": "list[float]",
}
_LOOPS = {str: "LoopString", int: "LoopInt", float: "LoopDouble"}
_LOOP_TYPES = {v: k for k, v in _LOOPS.items()}
#: BT.CPP v4 node names the importer understands.
BTCPP_NODES = ("Sequence", "SequenceWithMemory", "ReactiveSequence", "Fallback",
               "ReactiveFallback", "Parallel", "RetryUntilSuccessful", "Timeout", "Repeat",
               "ForceSuccess", "KeepRunningUntilFailure", "Inverter", "RunOnce", "SubTree",
               *_LOOP_TYPES)


# ---------------------------------------------------------------------------------- export


def _error(node: Node, message: str) -> ConfigError:
    return node.error(message)


def port_text(value: Any, node: Node | None = None) -> str:
    """A parameter value as BT.CPP port text (``{name}``, ``{@key}``, ``a;b``, ``true``)."""
    if isinstance(value, ParamRef):
        return "{" + value.name + "}"
    if isinstance(value, BlackboardRef):
        return "{@" + value.key + "}"
    if isinstance(value, bool):
        return "true" if value else "false"
    if value is None:
        return ""
    if isinstance(value, list | tuple):
        items = [port_text(v, node) for v in value]
        if any(";" in item for item in items) and node is not None:
            raise _error(node, f"list item containing ';' cannot be a BT.CPP port: {value!r}")
        return ";".join(items)
    if isinstance(value, float):
        return repr(value)
    text = str(value)
    if text.startswith("{") and text.endswith("}") and node is not None:
        raise _error(node, f"the literal {text!r} would read as a BT.CPP blackboard reference")
    return text


def _annotation_cpp(annotation: Any) -> str:
    args = [a for a in typing.get_args(annotation) if a is not type(None)]
    origin = typing.get_origin(annotation)
    if origin is tuple:
        return f"std::vector<{_annotation_cpp(args[0])}>"
    if args and origin is not tuple:  # Optional[X]
        return _annotation_cpp(args[0])
    return {str: "std::string", int: "int", float: "double", bool: "bool"}.get(
        annotation, getattr(annotation, "__name__", str(annotation)))


class _Exporter:
    def __init__(self, mission: Mission, registry: BehaviourRegistry) -> None:
        self.registry = registry
        self.missions = [mission, *mission.subtrees()]
        self.ids: dict[str, str] = {}
        for m in self.missions:
            ident, n = m.name, 1
            while ident in self.ids.values():
                n += 1
                ident = f"{m.name}_{n}"
            self.ids[m.path] = ident
        self.leaves: set[str] = set()
        self.errors: list[ConfigError] = []

    def document(self) -> ET.Element:
        main = self.missions[0]
        root = ET.Element("root", {"BTCPP_format": BTCPP_FORMAT,
                                   "main_tree_to_execute": self.ids[main.path]})
        for mission in self.missions:
            attrs = {"ID": self.ids[mission.path]}
            if mission.description:
                attrs["_description"] = mission.description.strip()
            tree = ET.SubElement(root, "BehaviorTree", attrs)
            self.node(tree, mission.tree, mission)
        model = ET.SubElement(root, "TreeNodesModel")
        for name in sorted(self.leaves):
            spec = self.registry.get(name)
            assert spec is not None
            action = ET.SubElement(model, "Action", {"ID": name})
            for p in spec.parameters:
                attrs = {"name": p.name, "type": _annotation_cpp(p.annotation)}
                if not p.required and p.default is not None:
                    attrs["default"] = port_text(p.default)
                ET.SubElement(action, "input_port", attrs).text = p.doc or None
        for mission in self.missions:
            sub = ET.SubElement(model, "SubTree", {"ID": self.ids[mission.path]})
            for p in mission.parameters.values():
                attrs = {"name": p.name, "type": CPP_TYPES[p.type]}
                if not p.required:
                    attrs["default"] = port_text(p.default)
                ET.SubElement(sub, "input_port", attrs).text = p.doc or None
        return root

    def node(self, parent: ET.Element, node: Node, mission: Mission) -> None:
        try:
            self._node(parent, node, mission)
        except ConfigError as error:
            self.errors.append(error)

    def _el(self, parent: ET.Element, tag: str, node: Node, default_name: str,
            **ports: str) -> ET.Element:
        attrs = {} if node.name == default_name else {"name": node.name}
        attrs.update(ports)
        return ET.SubElement(parent, tag, attrs)

    def _node(self, parent: ET.Element, node: Node, mission: Mission) -> None:
        args = node.args
        if node.kind == "leaf":
            self.leaves.add(node.type)
            ports = {k: port_text(v, node) for k, v in args.items()}
            self._el(parent, node.type, node, node.type, **ports)
            return
        if node.kind == "composite":
            if node.type == "parallel":
                if not args.get("synchronise", True):
                    raise _error(node, "parallel synchronise: false has no BT.CPP v4 "
                                 "equivalent (its Parallel does not re-tick finished children)")
                count = "1" if args["policy"] == "success_on_one" else "-1"
                el = self._el(parent, "Parallel", node, "parallel", success_count=count,
                              failure_count="1")
            elif node.type == "sequence":
                tag = "Sequence" if args["memory"] else "ReactiveSequence"
                el = self._el(parent, tag, node, "sequence")
            else:
                tag = "Fallback" if args["memory"] else "ReactiveFallback"
                el = self._el(parent, tag, node, "selector")
            for child in node.children:
                self.node(el, child, mission)
            return
        if node.kind == "decorator":
            self._decorator(parent, node, mission)
            return
        if node.kind == "for_each":
            items = args["items"]
            if isinstance(items, ParamRef):
                declared = PARAMETER_TYPES[mission.parameters[items.name].type] \
                    if items.name in mission.parameters else tuple[str, ...]
                element = typing.get_args(declared)[0]
            else:
                element = type(items[0])
            el = self._el(parent, _LOOPS[element], node, "for_each",
                          queue=port_text(items, node), value="{" + args["as"] + "}")
            self.node(el, node.children[0], mission)
            return
        assert node.kind == "subtree" and node.mission is not None
        ident = self.ids[node.mission.path]
        ports = {"ID": ident}
        if node.name != node.mission.name:
            ports["name"] = node.name
        ports.update({k: port_text(v, node) for k, v in args["parameters"].items()})
        ET.SubElement(parent, "SubTree", ports)

    def _decorator(self, parent: ET.Element, node: Node, mission: Mission) -> None:
        args, kind = node.args, node.type
        if kind == "guard":
            el = self._el(parent, "ReactiveSequence", node, "guard")
        elif kind == "retry":
            el = self._el(parent, "RetryUntilSuccessful", node, "retry",
                          num_attempts=port_text(args["attempts"], node))
        elif kind == "timeout":
            value = args["timeout_s"]
            if isinstance(value, ParamRef):
                raise _error(node, f"timeout_s: {value} cannot be exported: BT.CPP's Timeout "
                             "takes msec and cannot scale a reference; use a number")
            el = self._el(parent, "Timeout", node, "timeout",
                          msec=str(round(float(value) * 1000)))
        elif kind == "repeat":
            el = self._el(parent, "Repeat", node, "repeat",
                          num_cycles=port_text(args["times"], node))
        elif kind == "until":
            if args.get("status", "success") == "success":
                el = self._el(parent, "RetryUntilSuccessful", node, "until", num_attempts="-1")
            else:
                outer = self._el(parent, "ForceSuccess", node, "until")
                el = ET.SubElement(outer, "KeepRunningUntilFailure")
        elif kind == "inverter":
            el = self._el(parent, "Inverter", node, "inverter")
        else:
            el = self._el(parent, "RunOnce", node, "run_once", then_skip="false")
        for child in node.children:
            self.node(el, child, mission)


def export_btcpp(mission: Mission, *, registry: BehaviourRegistry | None = None) -> str:
    """The BT.CPP v4 XML text of ``mission`` and its included missions.

    Raises ConfigErrors (at the mission nodes' locations) for what BT.CPP cannot express.
    """
    exporter = _Exporter(mission, registry or BehaviourRegistry.from_catalog())
    root = exporter.document()
    if exporter.errors:
        raise ConfigErrors(exporter.errors)
    ET.indent(root, space="  ")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") \
        + "\n"


# ---------------------------------------------------------------------------------- import


@dataclass
class XmlElement:
    """A parsed XML element with its 1-based line and column."""

    tag: str
    attrs: dict[str, str]
    line: int
    column: int
    children: list[XmlElement] = field(default_factory=list)
    text: str = ""


def parse_xml(text: str, path: str) -> XmlElement:
    """Parse ``text`` keeping element positions; no DTDs or entities (ConfigError)."""
    parser = expat.ParserCreate()
    stack: list[XmlElement] = []
    roots: list[XmlElement] = []

    def start(tag: str, attrs: dict[str, str]) -> None:
        el = XmlElement(tag, dict(attrs), parser.CurrentLineNumber,
                        parser.CurrentColumnNumber + 1)
        (stack[-1].children if stack else roots).append(el)
        stack.append(el)

    def end(tag: str) -> None:
        stack.pop()

    def doctype(*_: Any) -> None:
        raise ConfigError("DOCTYPE declarations are not allowed", path=path,
                          line=parser.CurrentLineNumber, column=parser.CurrentColumnNumber + 1)

    def data(text: str) -> None:
        if stack:
            stack[-1].text += text

    parser.StartElementHandler = start
    parser.CharacterDataHandler = data
    parser.EndElementHandler = end
    parser.StartDoctypeDeclHandler = doctype
    try:
        parser.Parse(text, True)
    except expat.ExpatError as exc:
        raise ConfigError(f"XML syntax error: {expat.errors.messages[exc.code]}", path=path,
                          line=exc.lineno, column=exc.offset + 1) from None
    return roots[0]


class _Importer:
    def __init__(self, path: str, registry: BehaviourRegistry) -> None:
        self.path = path
        self.registry = registry
        self.errors: list[ConfigError] = []
        self.params: dict[str, dict[str, dict[str, Any]]] = {}

    def err(self, el: XmlElement, message: str) -> None:
        self.errors.append(ConfigError(message, path=self.path, line=el.line, column=el.column))

    def run(self, text: str) -> tuple[str, dict[str, dict[str, Any]]]:
        root = parse_xml(text, self.path)
        if root.tag != "root":
            raise ConfigError(f"expected <root>, got <{root.tag}>", path=self.path,
                              line=root.line, column=root.column)
        if root.attrs.get("BTCPP_format") != BTCPP_FORMAT:
            raise ConfigError(f"<root> needs BTCPP_format=\"{BTCPP_FORMAT}\" (got "
                              f"{root.attrs.get('BTCPP_format')!r})", path=self.path,
                              line=root.line, column=root.column)
        trees: dict[str, XmlElement] = {}
        for el in root.children:
            if el.tag == "BehaviorTree":
                ident = el.attrs.get("ID")
                if not ident:
                    self.err(el, "<BehaviorTree> needs an ID")
                elif ident in trees:
                    self.err(el, f"duplicate BehaviorTree ID {ident!r}")
                else:
                    trees[ident] = el
            elif el.tag == "TreeNodesModel":
                self._model(el)
            elif el.tag != "include":
                self.err(el, f"unexpected <{el.tag}> in <root>")
            else:
                self.err(el, "<include> of other XML files is not supported; merge them")
        main = root.attrs.get("main_tree_to_execute") or (next(iter(trees)) if len(trees) == 1
                                                          else None)
        if main is None or main not in trees:
            raise ConfigErrors([*self.errors, ConfigError(
                f"main_tree_to_execute {main!r} names no <BehaviorTree>", path=self.path,
                line=root.line, column=root.column)])
        self.trees = trees
        missions: dict[str, dict[str, Any]] = {}
        for ident, el in trees.items():
            missions[ident] = self._mission(ident, el)
        if self.errors:
            raise ConfigErrors(self.errors)
        return main, missions

    def _model(self, model: XmlElement) -> None:
        for el in model.children:
            if el.tag != "SubTree":
                continue  # leaf models: our registry is the authority
            ports: dict[str, dict[str, Any]] = {}
            for port in el.children:
                if port.tag != "input_port" or "name" not in port.attrs:
                    continue
                cpp = port.attrs.get("type", "std::string")
                ptype = _FROM_CPP.get(cpp)
                if ptype is None:
                    self.err(port, f"unsupported port type {cpp!r}; known: "
                             + ", ".join(_FROM_CPP))
                    continue
                decl: dict[str, Any] = {"type": ptype}
                if "default" in port.attrs:
                    decl["default"] = _convert(port.attrs["default"],
                                               PARAMETER_TYPES[ptype])
                if port.text.strip():
                    decl["doc"] = port.text.strip()
                ports[port.attrs["name"]] = decl
            self.params[el.attrs.get("ID", "")] = ports

    def _mission(self, ident: str, el: XmlElement) -> dict[str, Any]:
        out: dict[str, Any] = {"name": ident}
        if el.attrs.get("_description"):
            out["description"] = el.attrs["_description"]
        if self.params.get(ident):
            out["parameters"] = self.params[ident]
        if len(el.children) != 1:
            self.err(el, f"<BehaviorTree ID={ident!r}> must have exactly one root node")
            return out
        out["tree"] = self.node(el.children[0], ident)
        return out

    def _children(self, el: XmlElement, ident: str) -> list[dict[str, Any]]:
        if not el.children:
            self.err(el, f"<{el.tag}> has no children")
        return [self.node(c, ident) for c in el.children]

    def _one(self, el: XmlElement, ident: str) -> dict[str, Any] | None:
        if len(el.children) != 1:
            self.err(el, f"<{el.tag}> must have exactly one child, has {len(el.children)}")
            return None
        return self.node(el.children[0], ident)

    def _number(self, el: XmlElement, port: str, kind: type, default: str | None = None) -> Any:
        text = el.attrs.get(port, default)
        if text is None:
            self.err(el, f"<{el.tag}> needs {port}=")
            return None
        ref = _ref(text)
        if ref is not None:
            return ref
        try:
            return kind(text)
        except ValueError:
            self.err(el, f"<{el.tag}> {port} must be a number, got {text!r}")
            return None

    def node(self, el: XmlElement, ident: str) -> dict[str, Any]:
        tag, attrs = el.tag, el.attrs
        out: dict[str, Any] = {}
        extra = [k for k in attrs if k != "name"]

        def start(kind: str, allowed: tuple[str, ...] = ()) -> dict[str, Any]:
            out["type"] = kind
            if "name" in attrs:
                out["name"] = attrs["name"]
            for key in extra:
                if key not in allowed:
                    self.err(el, f"<{tag}> port {key!r} is not supported")
            return out

        if tag in ("Action", "Condition"):
            tag = attrs.get("ID", "")
            extra = [k for k in extra if k != "ID"]
        if tag in ("Sequence", "SequenceWithMemory", "ReactiveSequence"):
            start("sequence")
            if tag == "ReactiveSequence":
                out["memory"] = False
            out["children"] = self._children(el, ident)
        elif tag in ("Fallback", "ReactiveFallback"):
            start("selector")
            if tag == "Fallback":
                out["memory"] = True
            out["children"] = self._children(el, ident)
        elif tag == "Parallel":
            start("parallel", ("success_count", "failure_count"))
            success = attrs.get("success_count", "-1")
            if attrs.get("failure_count", "1") != "1" or success not in ("-1", "1"):
                self.err(el, "Parallel: only success_count -1 (all) or 1 (one) with "
                         "failure_count 1 map to a mission parallel")
            if success == "1":
                out["policy"] = "success_on_one"
            out["children"] = self._children(el, ident)
        elif tag == "RetryUntilSuccessful":
            attempts = self._number(el, "num_attempts", int)
            if attempts == -1:
                start("until", ("num_attempts",))
            else:
                start("retry", ("num_attempts",))
                out["attempts"] = attempts
            out["child"] = self._one(el, ident)
        elif tag == "Timeout":
            start("timeout", ("msec",))
            msec = self._number(el, "msec", float)
            if isinstance(msec, str):
                self.err(el, "Timeout msec must be a number (a reference cannot be converted "
                         "to seconds)")
            elif msec is not None:
                seconds = msec / 1000.0
                out["timeout_s"] = int(seconds) if seconds.is_integer() else seconds
            out["child"] = self._one(el, ident)
        elif tag == "Repeat":
            start("repeat", ("num_cycles",))
            out["times"] = self._number(el, "num_cycles", int)
            out["child"] = self._one(el, ident)
        elif tag == "ForceSuccess" and len(el.children) == 1 and \
                el.children[0].tag == "KeepRunningUntilFailure":
            start("until")
            out["status"] = "failure"
            out["child"] = self._one(el.children[0], ident)
        elif tag == "Inverter":
            start("inverter")
            out["child"] = self._one(el, ident)
        elif tag == "RunOnce":
            start("run_once", ("then_skip",))
            out["child"] = self._one(el, ident)
        elif tag in _LOOP_TYPES:
            start("for_each", ("queue", "value", "if_empty"))
            queue, value = attrs.get("queue"), _ref(attrs.get("value", ""))
            if queue is None or not isinstance(value, str) or not value.startswith("$") \
                    or value.startswith("$blackboard."):
                self.err(el, f"<{tag}> needs queue= and value=\"{{variable}}\"")
            else:
                ref = _ref(queue)
                out["items"] = ref if ref is not None else _convert(
                    queue, tuple[_LOOP_TYPES[tag], ...])  # type: ignore[valid-type]
                out["as"] = value[1:]
            out["child"] = self._one(el, ident)
        elif tag == "SubTree":
            self._subtree(el, out)
        elif tag in self.registry:
            self._leaf(el, tag, extra, out)
        else:
            known = self.registry.names() + list(BTCPP_NODES)
            close = difflib.get_close_matches(tag, known, n=3, cutoff=0.6)
            hint = f"; did you mean {' or '.join(repr(c) for c in close)}?" if close else ""
            self.err(el, f"unknown node {tag!r}: not a known behaviour type or a supported "
                     f"BT.CPP node{hint}")
            out["type"] = tag
        return out

    def _subtree(self, el: XmlElement, out: dict[str, Any]) -> None:
        ident = el.attrs.get("ID")
        if ident not in self.trees:
            self.err(el, f"SubTree ID {ident!r} names no <BehaviorTree> in this file")
            return
        out["type"] = "include"
        if "name" in el.attrs:
            out["name"] = el.attrs["name"]
        out["file"] = f"{ident}.yaml"
        declared = self.params.get(ident, {})
        bindings: dict[str, Any] = {}
        for key, text in el.attrs.items():
            if key in ("ID", "name", "_autoremap"):
                continue
            ref = _ref(text)
            if ref is not None:
                bindings[key] = ref
            elif key in declared:
                bindings[key] = _convert(text, PARAMETER_TYPES[declared[key]["type"]])
            else:
                self.err(el, f"SubTree {ident!r} has no parameter {key!r}")
        if bindings:
            out["parameters"] = bindings

    def _leaf(self, el: XmlElement, tag: str, ports: list[str], out: dict[str, Any]) -> None:
        spec = self.registry.get(tag)
        assert spec is not None
        out["type"] = tag
        if "name" in el.attrs:
            out["name"] = el.attrs["name"]
        for key in ports:
            param = spec.parameter(key)
            if param is None:
                close = difflib.get_close_matches(key, [p.name for p in spec.parameters], n=2)
                hint = f"; did you mean {' or '.join(repr(c) for c in close)}?" if close else ""
                self.err(el, f"unknown port {key!r} for behaviour {tag!r}{hint}")
                continue
            text = el.attrs[key]
            ref = _ref(text)
            if ref is not None:
                out[key] = ref
                continue
            try:
                out[key] = _convert(text, param.annotation)
            except ValueError as exc:
                self.err(el, f"{tag} port {key!r}: {exc}")


def _ref(text: str) -> str | None:
    """``{name}`` -> ``$name``, ``{@key}`` -> ``$blackboard.key``; else None."""
    if len(text) > 2 and text.startswith("{") and text.endswith("}"):
        inner = text[1:-1]
        return f"$blackboard.{inner[1:]}" if inner.startswith("@") else f"${inner}"
    return None


def _convert(text: str, annotation: Any) -> Any:
    """Port text as a value of ``annotation`` (ValueError when it does not parse)."""
    origin = typing.get_origin(annotation)
    args = [a for a in typing.get_args(annotation) if a is not type(None)]
    if origin is tuple:
        return [_convert(t, args[0]) for t in text.split(";")] if text else []
    if args:  # Optional[X]
        return None if text == "" else _convert(text, args[0])
    if annotation is bool:
        if text.lower() in ("true", "1"):
            return True
        if text.lower() in ("false", "0"):
            return False
        raise ValueError(f"expected true or false, got {text!r}")
    if annotation is int:
        try:
            return int(text)
        except ValueError:
            raise ValueError(f"expected an integer, got {text!r}") from None
    if annotation is float:
        try:
            value = float(text)
        except ValueError:
            raise ValueError(f"expected a number, got {text!r}") from None
        return int(value) if value.is_integer() and "." not in text else value
    return text


def import_btcpp(path: str | Path, *, registry: BehaviourRegistry | None = None
                 ) -> tuple[str, dict[str, dict[str, Any]]]:
    """Read BT.CPP v4 XML: the main tree ID and one mission mapping per BehaviorTree ID.

    Raises ConfigError / ConfigErrors (``FILE:LINE:COL``) for unknown nodes, unsupported
    ports and malformed XML.
    """
    shown = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"cannot read XML file: {exc.strerror}", path=shown) from None
    return _Importer(shown, registry or BehaviourRegistry.from_catalog()).run(text)


def mission_yaml(mission: dict[str, Any]) -> str:
    """A mission mapping (from :func:`import_btcpp`) as YAML text."""
    return yaml.safe_dump(mission, sort_keys=False, allow_unicode=True, width=100)


def write_imported(path: str | Path, output: str | Path, *,
                   registry: BehaviourRegistry | None = None, force: bool = False) -> list[Path]:
    """Import ``path`` and write the main mission to ``output``, subtrees beside it.

    Refuses (UserError) to overwrite a different existing subtree file unless ``force``.
    Returns the files written.
    """
    main, missions = import_btcpp(path, registry=registry)
    output = Path(output)
    texts = {output: mission_yaml(missions[main])}
    for ident, mission in missions.items():
        if ident != main:
            texts[output.parent / f"{ident}.yaml"] = mission_yaml(mission)
    for target, text in texts.items():
        if (target != output and target.exists() and not force
                and target.read_text(encoding="utf-8") != text):
            raise UserError(f"{target}: exists and differs from the imported subtree; "
                            "use --force to overwrite")
    for target, text in texts.items():
        target.write_text(text, encoding="utf-8")
    return list(texts)
