"""ppc-graph's progress lines: one per event, on stderr (stdout keeps the summary)."""

from __future__ import annotations

import sys


def log(text: str) -> None:
    """Print ``ppc-graph: text`` to stderr at once."""
    print(f'ppc-graph: {text}', file=sys.stderr, flush=True)
