"""The ``chain-bag`` commands that work on files alone: info, compare,
replay, reindex, generate and duty."""

from __future__ import annotations

import argparse
import itertools
import json
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from chain_model_py.cliargs import DAMAGED, UsageError
from chain_model_py.outputs import output_file

from chain_model_py import design

from .bag import (
    Bag,
    BagWriteError,
    message_class,
    read_bag,
    reindex_bag,
)
from .bag_damage import Damage
from .bag_names import TopicNames, topic_names
from .batch import Progress, run_cases
from .compare import NUMERIC_TYPES, compare_bags
from .conductor import GRAPH_AWAITED
from .entry import INTERRUPTED
from .replay import replay
from .scenarios import INPUT_TOPICS, OUTPUT_TOPICS, SCENARIOS, expected_base, expected_topic, write_bag
from .signals import interrupt_on_signal

RIDER_TOPICS = ("/throttle", "/clutch")
"""The closed-loop graph's inputs from its rider."""


def _same_file(a: str, b: str) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:  # one of them does not exist
        return False


# -- info -----------------------------------------------------------------------


def cmd_info(args: argparse.Namespace, damage: Damage) -> int:
    bag = damage.read(args.bag)
    # A payload that is not a message of its type is damage too.
    bag.decodable(m for m in bag.messages if message_class(m.type_name) is not None)
    damage.report()
    data = {
        "topics": [{"name": t.name, "type": t.type_name, "count": t.count} for t in bag.topics.values()],
        "duration_s": bag.duration_s,
        "message_count": len(bag.messages),
    }
    if args.json:
        print(json.dumps(data, indent=2))
        return 0
    print(f"file:      {args.bag}")
    print(f"duration:  {bag.duration_s:.3f} s")
    print(f"messages:  {len(bag.messages)}")
    if bag.messages:
        print(f"start:     {bag.start_ns * 1e-9:.9f} s")
    width = max((len(t.name) for t in bag.topics.values()), default=5)
    for t in bag.topics.values():
        print(f"  {t.name:<{width}}  {t.type_name:<36} {t.count:>8}")
    return 0


# -- compare --------------------------------------------------------------------


def cmd_compare(args: argparse.Namespace, damage: Damage) -> int:
    expected, actual = damage.read(args.expected), damage.read(args.actual, topic_names(args))
    reports = compare_bags(
        expected, actual, args.atol, args.rtol, args.window, args.min_coverage, args.time_offset, args.exact
    )
    damage.report()
    if not reports:
        raise UsageError(f"chain-bag compare: {args.expected} has no numeric topics to compare")
    width = max(len(actual.recorded_name(r.topic)) for r in reports)
    for r in reports:
        verdict = "ok" if r.ok else "MISMATCH"
        detail = f"{r.mismatches} of {r.compared} samples off"
        if r.mismatches:
            detail += f", worst by {r.worst_error:.3g} at {r.worst_time_s:.3f} s"
        if r.note:
            detail += f"; {r.note}"
        print(f"{actual.recorded_name(r.topic):<{width}}  {verdict:<8}  {detail}")
    bad = [r for r in reports if not r.ok]
    print(f"{len(reports) - len(bad)} passed, {len(bad)} failed")
    return 1 if bad else 0


# -- replay and generate --------------------------------------------------------


def _not_replayable(bag: Bag, names: TopicNames) -> str | None:
    """Why ``bag`` cannot be replayed through the model, and what to run
    instead; None if it can, or if damage may have taken what it lacks (the
    replay then finds nothing, exit 1)."""
    missing = [names.recorded(t) for t in INPUT_TOPICS if t not in bag.topics]
    rider = [t for t in RIDER_TOPICS if t in bag.topics]
    if missing and rider:
        # The tick from the rider's and the expected samples alone: the graph's
        # own outputs, recorded with them, come at a host's jitter.
        paced = [*rider, *(t for t in bag.topics if expected_base(t) is not None)]
        instants = sorted({m.log_time_ns for m in bag.on(*paced)})
        step_ns = min((b - a for a, b in itertools.pairwise(instants)), default=0)
        tick = f" --tick-hz {1e9 / step_ns:g}" if step_ns else ""
        inputs = " ".join(bag.recorded_name(t) for t in rider)
        awaited = " ".join(names.recorded(t) for t in GRAPH_AWAITED)
        return (
            f"{bag.path} is a closed-loop bag (the rider's {', '.join(bag.recorded_name(t) for t in rider)}, "
            f"no {' or '.join(missing)}), which replay cannot step chain_drive's model on; conduct the closed-loop "
            f"graph through it: chain-bag play {bag.path} --lockstep{tick} --topics {inputs} --await {awaited}"
        )
    if bag.warnings:
        return None
    if missing:
        return f"{bag.path} has no {' or '.join(missing)}: nothing to replay through the model"
    if not any(expected_topic(t) in bag.topics for t in OUTPUT_TOPICS):
        return (
            f"{bag.path} has no expected outputs ({names.recorded(expected_topic('wheel/torque'))}, ...) to "
            "replay against; a recording is checked with chain-bag compare EXPECTED.mcap RECORDING.mcap"
        )
    return None


def cmd_replay(args: argparse.Namespace, damage: Damage) -> int:
    names = topic_names(args)
    if os.path.isdir(args.bag):
        return _replay_folder(args, names)
    bag = damage.read(args.bag, names, bulk=True)
    refusal = _not_replayable(bag, names)
    if refusal is not None:
        raise UsageError(f"chain-bag replay: {refusal}")
    t0 = time.perf_counter()
    report = replay(bag)
    elapsed = max(time.perf_counter() - t0, 1e-9)
    damage.report()
    for line in report.mismatches:
        print(f"mismatch: {line}")
    print(
        f"{report.ticks} ticks, {report.compared} values, largest relative error {report.max_relative_error:.3g}, "
        f"{bag.duration_s / elapsed:.0f}x real time"
    )
    return 0 if report.ok else 1


class BagOutcome(NamedTuple):
    """What a command did with one bag of a folder: its exit status (as for
    the bag alone), its warnings, and its summary line."""

    status: int
    warnings: list[str]
    line: str


def replay_file(case: tuple[str, TopicNames]) -> BagOutcome:
    """``chain-bag replay`` of one bag of a folder (a worker runs this)."""
    path, names = case
    bag = read_bag(path, bulk=True)
    names.view(bag)
    refusal = _not_replayable(bag, names)
    if refusal is not None:
        return BagOutcome(2, bag.warnings, f"not replayable: {refusal}")
    report = replay(bag)
    detail = f"{report.ticks} ticks, {report.compared} values, largest relative error {report.max_relative_error:.3g}"
    if report.mismatches:
        detail += f"; first mismatch: {report.mismatches[0]}"
    status = 1 if not report.ok else DAMAGED if bag.warnings else 0
    return BagOutcome(status, bag.warnings, ("ok" if report.ok else "MISMATCH") + f"  {detail}")


def duty_file(case: tuple[str, TopicNames, str]) -> BagOutcome:
    """``chain-bag duty`` of one bag of a folder into ``target`` (a worker runs this)."""
    path, names, target = case
    bag = read_bag(path, bulk=True)
    names.view(bag)
    samples = _write_duty(bag, names, path, target)
    return BagOutcome(DAMAGED if bag.warnings else 0, bag.warnings, f"wrote {samples} samples to {target}")


def _bags_in(folder: str, command: str) -> list[str]:
    bags = sorted(str(p) for p in Path(folder).glob("*.mcap") if p.is_file())
    if not bags:
        raise UsageError(f"chain-bag {command}: {folder} holds no .mcap files")
    return bags


def _over_folder(args: argparse.Namespace, command: str, work: Callable[[Any], BagOutcome], cases: list[Any]) -> int:
    """Each bag of a folder as a case on the batch engine: a line a bag,
    its warnings, and the worst exit status of them all."""
    if args.scheduler is not None:
        # The cluster's workers are stopped on the way out, not left behind.
        interrupt_on_signal(INTERRUPTED, "chain-bag: interrupted")
    outcomes = run_cases(work, cases, args.scheduler, args.workers, Progress(len(cases), f"chain-bag {command}"))
    worst = 0
    for o in outcomes:
        path = o.case[0]
        if o.result is None:
            status, line, warnings = 2, f"failed: {o.error}", []
        else:
            status, warnings, line = o.result
        for warning in warnings:
            print(f"chain-bag: warning: {warning}", file=sys.stderr)
        print(f"{path}: {line}")
        worst = max(worst, status, key=_SEVERITY.index)
    print(f"{len(outcomes)} bags: {sum(o.result is not None and o.result.status == 0 for o in outcomes)} clean")
    return worst


_SEVERITY = (0, DAMAGED, 1, 2)
"""Exit statuses, least severe first: a mismatch outranks damage, and a bag
that cannot be used outranks them all."""


def _replay_folder(args: argparse.Namespace, names: TopicNames) -> int:
    return _over_folder(args, "replay", replay_file, [(p, names) for p in _bags_in(args.bag, "replay")])


def cmd_reindex(args: argparse.Namespace, damage: Damage) -> int:
    bag = read_bag(args.bag)
    target = args.bag if args.output is None else args.output
    if bag.left_out and _same_file(target, args.bag):
        # What was left out is still in the file, for a better tool to
        # recover: replacing it would destroy it.
        raise UsageError(
            f"chain-bag reindex: {args.bag}: {bag.left_out} damaged chunks, records or messages cannot be read; "
            "not replacing it with the rest (give -o OUT.mcap to write what can be read)"
        )
    damage.bags.append(bag)
    damage.report()
    # The target appears whole or not at all, and a write error names it.
    with output_file(target) as partial:
        try:
            reindex_bag(bag, partial)
        except BagWriteError as exc:
            raise BagWriteError(target, exc.reason) from None
    print(f"wrote {len(bag.messages)} messages on {len(bag.topics)} topics to {target}", file=sys.stderr)
    return 0


def cmd_generate(args: argparse.Namespace, damage: Damage) -> int:
    names = {s.name for s in SCENARIOS}
    unknown = [n for n in args.only or () if n not in names]
    if unknown:
        raise UsageError(f"chain-bag generate: no scenario {', '.join(unknown)} (there are {', '.join(sorted(names))})")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    summaries = []
    for scenario in SCENARIOS:
        if args.only and scenario.name not in args.only:
            continue
        summaries.append(write_bag(scenario, out / f"{scenario.name}.mcap"))
    text = json.dumps(summaries, indent=2) + "\n"
    (out / "summary.json").write_text(text)
    print(text, end="")
    return 0


def cmd_duty(args: argparse.Namespace, damage: Damage) -> int:
    """The engine's speed and torque in a bag, each held at every sample time
    of either, as the duty cycle ``chain-model select --duty`` reads; for a
    folder, one CSV per bag in the folder ``--output``."""
    names = topic_names(args)
    if os.path.isdir(args.bag):
        out = Path(args.output)
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise UsageError(f"chain-bag duty: cannot make the folder {out}: {exc.strerror}") from None
        cases = [(p, names, str(out / (Path(p).stem + ".csv"))) for p in _bags_in(args.bag, "duty")]
        return _over_folder(args, "duty", duty_file, cases)
    if not args.output or args.output.endswith(os.sep) or os.path.isdir(args.output):
        raise UsageError(f"chain-bag duty: -o {args.output!r} must name a file for one bag")
    bag = damage.read(args.bag, names, bulk=True)
    damage.report()
    samples = _write_duty(bag, names, args.bag, args.output)
    print(f"wrote {samples} samples to {args.output}", file=sys.stderr)
    return 0


def _write_duty(bag: Bag, names: TopicNames, path: str, target: str) -> int:
    """The bag's duty cycle written to ``target``; its sample count."""
    (s_t, s_v), (c_t, c_v) = (bag.numbers(topic, NUMERIC_TYPES) for topic in INPUT_TOPICS)
    if s_t.size < 2 or c_t.size < 2:
        wanted = " and ".join(names.recorded(t) for t in INPUT_TOPICS)
        raise UsageError(f"chain-bag duty: {path} has no {wanted} samples")
    times = np.union1d(s_t, c_t).astype(np.float64)
    speed, torque = design.held(s_t.astype(np.float64), s_v, times), design.held(c_t.astype(np.float64), c_v, times)
    try:
        duty = design.Duty.from_arrays(times * 1e-9, speed, torque, path)
    except design.DesignError as exc:
        raise UsageError(f"chain-bag duty: {exc}") from None
    with output_file(target) as partial:
        design.write_duty_csv(duty, partial)
    return int(times.size)
