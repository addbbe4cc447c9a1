"""How a bag names the node's topics: a namespace and remapping rules read
as ROS reads ``--ros-args -r __ns:=NS -r FROM:=TO``, so that the commands
that look topics up by their default names (``/engine/speed``,
``/expected/wheel/torque``) read a recording of a node that was moved.

A bag is viewed through the names: a topic recorded where the node's topic
X went is seen as ``/X``, and ``/expected/`` followed by it as
``/expected/X``; a topic outside the namespace that no rule names keeps its
name (``/parameter_events``, ``/scenario/phase``) unless a topic of the node
now takes that name, which hides it.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass

from chain_model_py.cliargs import UsageError
from rclpy.expand_topic_name import expand_topic_name

from .bag import Bag, BagTopic
from .ros_params import NODE_NAME
from .scenarios import expected_base, expected_topic


def _expanded(name: str, namespace: str) -> str:
    """``name`` as rcl expands it for chain_drive in ``namespace``."""
    try:
        return str(expand_topic_name(name, NODE_NAME, namespace))
    except ValueError as exc:  # rcl's message, then where in its source
        raise argparse.ArgumentTypeError(str(exc).split(", at ")[0]) from None


def namespace_type(text: str) -> str:
    """An argparse type: a namespace, made absolute (``bike`` is ``/bike``)."""
    name = text if text.startswith("/") else f"/{text}"
    if name != "/":
        name = name.rstrip("/")
        _expanded("x", name)
    return name


def remap_type(text: str) -> tuple[str, str]:
    """An argparse type: ``FROM:=TO``, each a topic name."""
    source, sep, target = text.partition(":=")
    if not sep or not source or not target:
        raise argparse.ArgumentTypeError(f"{text!r} is not FROM:=TO")
    if source.startswith("__"):
        raise argparse.ArgumentTypeError(f"{text!r}: give the namespace with --namespace")
    if ":" in source:
        raise argparse.ArgumentTypeError(f"{text!r}: a rule for one node (NODE:FROM:=TO) does not apply to a bag")
    return source, target


@dataclass(frozen=True)
class TopicNames:
    """The node's namespace and its remapping rules (FROM, TO as given)."""

    namespace: str = "/"
    rules: tuple[tuple[str, str], ...] = ()

    @property
    def moved(self) -> bool:
        return self.namespace != "/" or bool(self.rules)

    def full_rules(self) -> list[tuple[str, str]]:
        """The rules with both names expanded in the namespace
        (ArgumentTypeError for a name rcl refuses)."""
        return [(_expanded(a, self.namespace), _expanded(b, self.namespace)) for a, b in self.rules]

    def recorded(self, default: str) -> str:
        """Where the node's topic of default name ``default`` (``/engine/speed``)
        is recorded: in the namespace, then through the first rule that
        matches it, as rcl remaps."""
        base = expected_base(default)
        if base is not None:
            return expected_topic(self.recorded(base))
        full = _expanded(default.lstrip("/"), self.namespace)
        for source, target in self.full_rules():
            if source == full:
                return target
        return full

    def _default(self, recorded: str, rules: list[tuple[str, str]]) -> tuple[str, int] | None:
        """The default name a recorded topic is seen under, and how surely it
        is the node's: 2 a rule's target, 1 in the namespace, 0 neither;
        None for a name the node's topic was remapped away from."""
        base = expected_base(recorded)
        if base is not None:
            seen = self._default(base, rules)
            return None if seen is None else (expected_topic(seen[0]), seen[1])
        first: dict[str, str] = {}
        for source, target in rules:
            first.setdefault(source, target)
        for source, target in first.items():
            if target == recorded:
                return self._relative(source), 2
        if recorded in first:
            return None
        inside = self.namespace != "/" and recorded.startswith(self.namespace + "/")
        return (self._relative(recorded), 1) if inside else (recorded, 0)

    def _relative(self, full: str) -> str:
        if self.namespace != "/" and full.startswith(self.namespace + "/"):
            return full.removeprefix(self.namespace)
        return full

    def view(self, bag: Bag) -> None:
        """Rename ``bag``'s topics in place to the names the commands look
        up; a recorded name is kept for the messages that name a topic."""
        if not self.moved:
            return
        rules = self.full_rules()
        seen: dict[str, tuple[int, BagTopic]] = {}
        for topic in bag.topics.values():
            if (default := self._default(topic.name, rules)) is None:
                continue
            name, rank = default
            if name not in seen or rank > seen[name][0]:
                seen[name] = (rank, topic)
        if self.namespace != "/" and not any(rank for rank, _ in seen.values()):
            raise UsageError(
                f"chain-bag: {bag.path} has no topic under {self.namespace} (drop --namespace, or give the one it "
                "was recorded in)"
            )
        renamed = {topic.name: name for name, (_, topic) in seen.items()}
        bag.topics = {}
        for name, (_, topic) in seen.items():
            topic.recorded_as, topic.name = topic.name, name
            bag.topics[name] = topic
        bag.messages = [m._replace(topic=renamed[m.topic]) for m in bag.messages if m.topic in renamed]
        bag.columns = {renamed[t]: c for t, c in bag.columns.items() if t in renamed}


def add_name_options(parser: argparse.ArgumentParser) -> None:
    """--namespace and --remap, for a command that looks topics up by name."""
    parser.add_argument(
        "--namespace",
        type=namespace_type,
        default="/",
        metavar="NS",
        help="the node ran in NS (--ros-args -r __ns:=NS): its topics are looked up under NS",
    )
    parser.add_argument(
        "--remap",
        type=remap_type,
        action="append",
        default=[],
        metavar="FROM:=TO",
        help="the node's topic FROM was remapped to TO (as --ros-args -r FROM:=TO, names relative to NS); repeatable",
    )


def topic_names(args: argparse.Namespace) -> TopicNames:
    """The names a command's options give (none for a command without them)."""
    names = TopicNames(getattr(args, "namespace", "/"), tuple(getattr(args, "remap", ())))
    try:
        names.full_rules()
    except argparse.ArgumentTypeError as exc:
        raise UsageError(f"chain-bag: --remap: {exc}") from None
    return names
