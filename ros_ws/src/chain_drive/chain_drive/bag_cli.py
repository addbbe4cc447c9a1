"""``chain-bag``: record, play, inspect, compare, replay, plot, reindex and
generate MCAP bags.

Exit status: 0 success, 1 a comparison or replay mismatch, 2 bad arguments
or a file that cannot be read as a bag or cannot be written (one line on
standard error), 3 the command ran on the readable part of a damaged bag: a
truncation, a chunk that fails its CRC, a message that does not decode or a
topic of the wrong type, each left out with a warning line, 4 a lockstep
play whose participant never appeared or did not answer a tick.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence

from chain_model_py.cliargs import (
    DAMAGED,
    OneLineParser,
    UsageError,
    bounded_float,
    exit_status,
    finite_float,
    positive_count,
)
from rclpy.validate_full_topic_name import validate_full_topic_name

from .bag import (
    FLUSH_INTERVAL_S,
    BagError,
)
from .bag_damage import Damage
from .bag_graph import cmd_play, cmd_record
from .bag_names import add_name_options
from .bag_offline import cmd_compare, cmd_duty, cmd_generate, cmd_info, cmd_reindex, cmd_replay
from .batch import DEFAULT_SCHEDULER, BatchError, scheduler_arg
from .conductor import CHAIN_DRIVE_AWAITED, GRAPH_AWAITED

# Longer waits are a typing error, and time.sleep overflows near 3e11 s.
MAX_WAIT_S = 86_400.0
MIN_RATE = 1e-3


def _time_offset(text: str) -> float | None:
    return None if text == "auto" else finite_float(text)


def _output(text: str) -> str:
    """An argparse type: the name of a file to write (not empty, not a folder)."""
    if not text:
        raise argparse.ArgumentTypeError("the file name is empty")
    if text.endswith(os.sep) or os.path.isdir(text):
        raise argparse.ArgumentTypeError(f"{text!r} is a folder, not a file")
    return text


def _topic(text: str) -> str:
    name = text if text.startswith("/") else f"/{text}"
    try:
        validate_full_topic_name(name)
    except Exception as exc:  # rclpy's InvalidTopicNameException, with a multi-line message
        first = str(exc).splitlines()[0]
        raise argparse.ArgumentTypeError(f"{text!r} is not a topic name ({first})") from None
    return name


def add_batch_options(parser: argparse.ArgumentParser) -> None:
    """--scheduler and --workers: where the bags of a folder go."""
    parser.add_argument(
        "--scheduler",
        type=scheduler_arg,
        default=DEFAULT_SCHEDULER,
        metavar="ADDR",
        help="for a folder: a Dask scheduler (tcp://host:8786), 'local' (default: a LocalCluster here) or 'serial'",
    )
    parser.add_argument(
        "--workers", type=positive_count, metavar="N", help="for a folder on 'local': worker processes (default: cores)"
    )


def cmd_plot(args: argparse.Namespace, damage: Damage) -> int:
    # matplotlib only for the command that draws.
    from .bag_plot import cmd_plot as plot

    return plot(args, damage)


def _check_lockstep_options(args: argparse.Namespace, argv: Sequence[str]) -> None:
    """--await, --tick-hz and --answer-timeout belong to --lockstep, which implies --clock."""
    if args.lockstep:
        args.clock = True
        return
    given = [o for o in ("--await", "--tick-hz", "--answer-timeout") if any(a.split("=")[0] == o for a in argv)]
    if given:
        raise UsageError(f"chain-bag play: {', '.join(given)} needs --lockstep")


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog="chain-bag",
        description="Record, play, inspect, compare, replay, plot, reindex and generate rosbag2-compatible MCAP bags "
        "for chain_drive.",
    )
    sub = parser.add_subparsers(dest="command", required=True, parser_class=OneLineParser)
    wait = bounded_float(0.0, MAX_WAIT_S)

    rec = sub.add_parser(
        "record",
        help=f"record topics to an MCAP file until Ctrl-C or SIGTERM; on the disk every {FLUSH_INTERVAL_S:g} s",
    )
    rec.add_argument("-o", "--output", required=True, type=_output, metavar="FILE.mcap", help="a new file")
    rec.add_argument(
        "topics",
        nargs="*",
        type=_topic,
        metavar="TOPIC",
        help="topics to record (default: all but /rosout and /parameter_events)",
    )
    rec.set_defaults(func=cmd_record)

    play = sub.add_parser("play", help="publish a bag's messages with their recorded timing")
    play.add_argument("bag", metavar="FILE.mcap")
    play.add_argument(
        "--rate",
        type=bounded_float(MIN_RATE, 1e9),
        default=1.0,
        help=f"speed factor, at least {MIN_RATE:g} (default 1)",
    )
    play.add_argument("--topics", nargs="+", type=_topic, metavar="TOPIC", help="play only these topics")
    play.add_argument(
        "--clock", action="store_true", help="also publish /clock with the bag's time, after each instant's messages"
    )
    play.add_argument(
        "--delay",
        type=wait,
        default=0.5,
        metavar="S",
        help=f"seconds to wait before playing, 0 to {MAX_WAIT_S:g} (default 0.5)",
    )
    play.add_argument(
        "--wait-for-subscribers",
        type=bounded_float(0.0, MAX_WAIT_S, low_open=True),
        metavar="S",
        help="first wait up to S seconds until every played topic has a subscriber and every node named in "
        "/parameter_events offers its parameter service",
    )
    play.add_argument(
        "--lockstep",
        action="store_true",
        help="conduct the graph (implies --clock): each tick's messages, then its /clock, then wait until every "
        "--await topic has a message stamped with the tick; --rate is then an upper bound on the pace",
    )
    play.add_argument(
        "--await",
        dest="awaited",
        nargs="+",
        type=_topic,
        default=[CHAIN_DRIVE_AWAITED],
        metavar="TOPIC",
        help=f"with --lockstep: the stamped topics (a header) each participant answers a tick on (default "
        f"{CHAIN_DRIVE_AWAITED}, chain_drive_node's; the closed-loop graph: {' '.join(GRAPH_AWAITED)})",
    )
    play.add_argument(
        "--tick-hz",
        type=bounded_float(1e-3, 1e6, low_open=True),
        metavar="HZ",
        help="with --lockstep: tick on an even grid at HZ over the bag's span (default: at each played instant)",
    )
    play.add_argument(
        "--answer-timeout",
        type=bounded_float(0.0, MAX_WAIT_S, low_open=True),
        default=10.0,
        metavar="S",
        help="with --lockstep: how long a tick waits for its answers before the play fails, exit 4 (default 10)",
    )
    play.add_argument(
        "--clock-subscribers",
        type=positive_count,
        default=1,
        metavar="N",
        help="with --clock and --wait-for-subscribers: wait for N nodes subscribed to /clock, one per node on sim "
        "time (a recorder on sim time counts; default 1)",
    )
    play.set_defaults(func=cmd_play)

    info = sub.add_parser("info", help="topics, types, message counts and duration of a bag")
    info.add_argument("bag", metavar="FILE.mcap")
    info.add_argument("--json", action="store_true")
    info.set_defaults(func=cmd_info)

    tolerance = bounded_float(0.0, 1e300)
    cmp_ = sub.add_parser("compare", help="compare the numeric topics of two bags; exit 1 on a mismatch")
    cmp_.add_argument("expected", metavar="EXPECTED.mcap")
    cmp_.add_argument("actual", metavar="ACTUAL.mcap")
    cmp_.add_argument("--atol", type=tolerance, default=1e-6, help="absolute tolerance, >= 0 (default 1e-6)")
    cmp_.add_argument("--rtol", type=tolerance, default=1e-6, help="relative tolerance, >= 0 (default 1e-6)")
    cmp_.add_argument(
        "--window",
        type=wait,
        default=0.05,
        metavar="S",
        help="time window an actual sample may be off by (default 0.05 s)",
    )
    cmp_.add_argument(
        "--min-coverage",
        type=bounded_float(0.0, 1.0),
        default=0.9,
        help="share of the expected time span the actual topic must cover, 0 to 1 (default 0.9)",
    )
    cmp_.add_argument(
        "--time-offset",
        type=_time_offset,
        default=None,
        metavar="S|auto",
        help="actual minus expected time; auto (default): 0 if the bags overlap, else align their starts",
    )
    cmp_.add_argument(
        "--exact",
        action="store_true",
        help="sample for sample (a lockstep recording): every expected sample needs an actual one at the same "
        "nanosecond, within the tolerances; --window, --min-coverage and --time-offset do not apply",
    )
    add_name_options(cmp_)
    cmp_.set_defaults(func=cmd_compare)

    rep = sub.add_parser(
        "replay", help="replay a regression bag (or every bag of a folder) through the model, deterministically"
    )
    rep.add_argument("bag", metavar="FILE.mcap|FOLDER")
    add_name_options(rep)
    add_batch_options(rep)
    rep.set_defaults(func=cmd_replay)

    plot = sub.add_parser(
        "plot", help="draw every numeric topic against time, the expected outputs over the topics they expect"
    )
    plot.add_argument("bag", metavar="FILE.mcap")
    plot.add_argument(
        "--topics", nargs="+", type=_topic, metavar="TOPIC", help="only these topics (each with its expectation)"
    )
    plot.add_argument(
        "-o", "--output", type=_output, metavar="OUT.png", help="the PNG to write (default: FILE's name, .png, here)"
    )
    add_name_options(plot)
    plot.set_defaults(func=cmd_plot)

    rei = sub.add_parser(
        "reindex",
        help="rewrite what can be read of a bag (one never closed, or damaged) as a complete, indexed bag",
    )
    rei.add_argument("bag", metavar="FILE.mcap")
    rei.add_argument(
        "-o",
        "--output",
        type=_output,
        metavar="OUT.mcap",
        help="write here (default: replace FILE.mcap, which a damaged bag refuses)",
    )
    rei.set_defaults(func=cmd_reindex)

    duty = sub.add_parser(
        "duty", help="write a bag's (or each bag of a folder's) /engine/speed and /engine/torque as a duty-cycle CSV"
    )
    duty.add_argument("bag", metavar="FILE.mcap|FOLDER")
    duty.add_argument(
        "-o",
        "--output",
        required=True,
        metavar="DUTY.csv|FOLDER",
        help="for chain-model select --duty; for a folder of bags, a folder for one NAME.csv per bag",
    )
    add_name_options(duty)
    add_batch_options(duty)
    duty.set_defaults(func=cmd_duty)

    gen = sub.add_parser("generate", help="write the regression bags from their scenario definitions")
    gen.add_argument("--out", default="bags", metavar="DIR", help="folder (default bags)")
    gen.add_argument("--only", nargs="+", metavar="NAME", help="only these scenarios")
    gen.set_defaults(func=cmd_generate)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    ros_args: list[str] = []
    if "--ros-args" in argv:
        i = argv.index("--ros-args")
        argv, ros_args = argv[:i], argv[i + 1 :]
    damage = Damage()

    def run() -> int:
        parser = build_parser()
        args = parser.parse_args(argv)
        args.ros_args = ros_args
        if args.command == "play":
            _check_lockstep_options(args, argv)
        code = int(args.func(args, damage))
        damage.report()
        return DAMAGED if code == 0 and damage.found else code

    return exit_status("chain-bag", run, (BagError, BatchError))


if __name__ == "__main__":
    sys.exit(main())
