"""The damage a ``chain-bag`` command finds in the bags it reads: warnings
printed as they appear, and the exit status they make (3)."""

from __future__ import annotations

import sys

from .bag import (
    Bag,
    read_bag,
)
from .bag_names import TopicNames


class Damage:
    """The warnings of the bags a command reads, printed as they appear;
    any of them makes the exit status 3."""

    def __init__(self) -> None:
        self.bags: list[Bag] = []
        self._printed: dict[int, int] = {}

    def read(self, path: str, names: TopicNames | None = None, bulk: bool = False) -> Bag:
        """The bag at ``path``, its topics seen through ``names`` (``bulk``:
        see :func:`read_bag`)."""
        bag = read_bag(path, bulk=bulk)
        if names is not None:
            names.view(bag)
        self.bags.append(bag)
        self.report()
        return bag

    def report(self) -> None:
        for bag in self.bags:
            done = self._printed.get(id(bag), 0)
            for warning in bag.warnings[done:]:
                print(f"chain-bag: warning: {warning}", file=sys.stderr)
            self._printed[id(bag)] = len(bag.warnings)

    @property
    def found(self) -> bool:
        return any(bag.warnings for bag in self.bags)
