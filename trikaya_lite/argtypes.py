"""argparse ``type=`` converters shared by the command lines (``python -m trikaya_lite``, ``... course``).

Each turns a bad value into an ``argparse.ArgumentTypeError`` that names it, so the command line
says what was wrong instead of a traceback.
"""

from __future__ import annotations

import argparse

__all__ = ["number_between"]


def number_between(what: str, low: float, high: float):
    """A converter to float for values in the open interval (low, high); ``what`` names the quantity."""

    def convert(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = None
        if value is None or not low < value < high:
            raise argparse.ArgumentTypeError(f"{what} must be a number in ({low:g}, {high:g}), got {text!r}")
        return value

    convert.__name__ = what.replace(" ", "_")  # argparse names the type in its own messages
    return convert
