"""Progress bars of long work, shared across layers: tqdm on a terminal,
nothing elsewhere."""

from __future__ import annotations

import sys

__all__ = ["progress_bar"]


class _NoBar:
    """What :func:`progress_bar` gives when it shows nothing."""

    def update(self, n: int = 1) -> None:
        pass

    def set_postfix_str(self, text: str) -> None:
        pass

    def set_description(self, text: str, refresh: bool = True) -> None:
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        pass


def progress_bar(total: int | None, initial: int, enabled: bool | None, desc: str, unit: str = "item"):
    """A tqdm bar of ``total`` ``unit``s (None: a count) from ``initial``, or a stand-in that
    shows nothing (``enabled`` None: when stderr is a terminal); use it in
    a ``with`` block."""
    if enabled is None:
        enabled = sys.stderr.isatty()
    if not enabled:
        return _NoBar()
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, desc=desc, unit=unit)
