"""The tools chain_drive offers the workspace's other packages: bags (read,
write, compare), the batch engine on Dask, the lockstep conductor, the regression bags' naming and a
clean stop of child processes.  A name is imported from its module when
first asked for, so that a launch file that only needs GRAPH_AWAITED loads
no bag library."""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .bag import Bag, BagError, BagWriter, read_bag
    from .batch import DEFAULT_SCHEDULER, BatchError, Outcome, Progress, run_cases, scheduler_arg
    from .compare import series
    from .conductor import GRAPH_AWAITED, Conductor, LockstepError
    from .entry import INTERRUPTED
    from .runtime import interrupt_all
    from .scenarios import expected_topic
    from .signals import interrupt_on_signal

__all__ = [
    "DEFAULT_SCHEDULER",
    "GRAPH_AWAITED",
    "INTERRUPTED",
    "Bag",
    "BagError",
    "BagWriter",
    "BatchError",
    "Conductor",
    "LockstepError",
    "Outcome",
    "Progress",
    "expected_topic",
    "interrupt_all",
    "interrupt_on_signal",
    "read_bag",
    "run_cases",
    "scheduler_arg",
    "series",
]

_HOMES = {
    "Bag": "bag",
    "BagError": "bag",
    "BagWriter": "bag",
    "read_bag": "bag",
    "DEFAULT_SCHEDULER": "batch",
    "BatchError": "batch",
    "Outcome": "batch",
    "Progress": "batch",
    "run_cases": "batch",
    "scheduler_arg": "batch",
    "series": "compare",
    "GRAPH_AWAITED": "conductor",
    "Conductor": "conductor",
    "LockstepError": "conductor",
    "interrupt_all": "runtime",
    "INTERRUPTED": "entry",
    "interrupt_on_signal": "signals",
    "expected_topic": "scenarios",
}
"""Each public name's module."""


def __getattr__(name: str) -> Any:
    home = _HOMES.get(name)
    if home is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{home}", __package__), name)
    globals()[name] = value
    return value
