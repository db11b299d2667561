"""A generated table between two marker lines of a doc (``MarkedTable``): the doc with the
table replaced, and the command line of the scripts that write one (write, or ``--check``
only)."""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Callable


@dataclass(frozen=True)
class MarkedTable:
    """The table ``make()`` (markers included) between ``begin`` and ``end`` in the doc at
    ``path``, written by ``scripts/SCRIPT``."""

    path: Path
    begin: str
    end: str
    make: Callable[[], str]
    script: str
    description: str

    def with_table(self, doc: str) -> str:
        """``doc`` with the text from ``begin`` to ``end`` replaced by ``make()``."""
        head, rest = doc.split(self.begin, 1)
        _, tail = rest.split(self.end, 1)
        return head + self.make() + tail

    def main(self, argv=None) -> int:
        """Rewrite the table in the doc, or with ``--check`` exit 1 if it differs."""
        ap = argparse.ArgumentParser(description=self.description)
        ap.add_argument("--check", action="store_true", help=f"exit 1 if {self.path.name} differs, write nothing")
        args = ap.parse_args(argv)
        doc = self.path.read_text()
        new = self.with_table(doc)
        if args.check:
            if new != doc:
                print(f"{self.path}: the table is out of date; run python scripts/{self.script}", file=sys.stderr)
                return 1
            return 0
        self.path.write_text(new)
        return 0
