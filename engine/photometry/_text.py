"""Line-aware number parsing shared by the IES and EULUMDAT readers.

Every failure is a PhotometryError naming the 1-based line and the field; nothing else
escapes (no IndexError, ValueError, OverflowError).
"""

from __future__ import annotations

import math
import re

import numpy as np

from engine.errors import PhotometryError

_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")

MAX_ANGLES = 10_000
"""Largest count of angles (C planes, γ angles, tilt angles) a file may declare."""
MAX_VALUES = 2_000_000
"""Largest count of intensity values a file may declare."""


def split_lines(text: str) -> list[str]:
    """Lines of a file, any of \\r\\n, \\n, \\r; a leading byte-order mark dropped."""
    if text.startswith("\ufeff"):
        text = text[1:]
    return text.replace("\r\n", "\n").replace("\r", "\n").split("\n")


def parse_float(token: str, *, line: int, field: str, decimal_comma: bool = False) -> float:
    """A finite decimal number; ``decimal_comma`` also accepts "0,5"."""
    s = token.strip()
    if decimal_comma and "," in s and "." not in s and s.count(",") == 1:
        s = s.replace(",", ".")
    if not _NUMBER.fullmatch(s):
        raise PhotometryError(f"expected a number, got {token.strip()[:40]!r}", line=line, field=field)
    value = float(s)
    if not math.isfinite(value):
        raise PhotometryError(f"number out of range: {s[:40]!r}", line=line, field=field)
    return value


def as_int(value: float, *, line: int, field: str) -> int:
    """An integral float as int (files often write counts as "1.0")."""
    if value != round(value) or abs(value) > 1e12:
        raise PhotometryError(f"expected a whole number, got {value:g}", line=line, field=field)
    return round(value)


def check_count(n: int, *, line: int, field: str, minimum: int = 1, maximum: int = MAX_ANGLES) -> int:
    """A declared count within [minimum, maximum]."""
    if n < minimum or n > maximum:
        raise PhotometryError(
            f"count {n} outside the supported range {minimum}..{maximum}", line=line, field=field
        )
    return n


class Tokens:
    """Whitespace- or comma-separated numbers over many lines, each remembering its line."""

    def __init__(self, lines: list[str], first_line: int):
        """``lines`` are the text lines; ``first_line`` the 1-based number of lines[0]."""
        self._tokens: list[tuple[str, int]] = []
        for k, text in enumerate(lines):
            for tok in text.replace(",", " ").split():
                self._tokens.append((tok, first_line + k))
        self._pos = 0
        self.block_lines = np.zeros(0, dtype=int)
        self._last_line = first_line + max(len(lines) - 1, 0)

    @property
    def remaining(self) -> int:
        return len(self._tokens) - self._pos

    def line(self) -> int:
        """Line of the next token (or the last line when exhausted)."""
        if self._pos < len(self._tokens):
            return self._tokens[self._pos][1]
        return self._last_line

    def float(self, field: str) -> float:
        if self._pos >= len(self._tokens):
            raise PhotometryError(f"file ends before {field}", line=self._last_line, field=field)
        tok, line = self._tokens[self._pos]
        self._pos += 1
        return parse_float(tok, line=line, field=field)

    def int(self, field: str) -> int:
        line = self.line()
        return as_int(self.float(field), line=line, field=field)

    def choice(self, field: str, allowed: tuple[int, ...], described: str) -> int:
        """The next integer, which must be one of ``allowed`` (``described`` for the message)."""
        line = self.line()
        value = self.int(field)
        if value not in allowed:
            raise PhotometryError(f"{field} must be {described}, got {value}", line=line, field=field)
        return value

    def floats(self, n: int, field: str) -> np.ndarray:
        """The next n numbers as a (n,) array; their lines in ``self.block_lines`` (n,)."""
        if self.remaining < n:
            raise PhotometryError(
                f"file ends after {self.remaining} of {n} values of {field}",
                line=self._last_line,
                field=field,
            )
        out = np.empty(n)
        self.block_lines = np.array([t[1] for t in self._tokens[self._pos : self._pos + n]], int)
        for k in range(n):
            out[k] = self.float(f"{field} [{k + 1}]")
        return out


def check_ascending(values: np.ndarray, lo: float, hi: float, *, lines: np.ndarray, field: str) -> None:
    """Angles (n,) strictly ascending within [lo, hi] [deg]; ``lines`` (n,) their lines."""
    outside = (values < lo - 1e-9) | (values > hi + 1e-9)
    if np.any(outside):
        k = int(np.argmax(outside))
        raise PhotometryError(
            f"angle {values[k]:g} outside [{lo:g}, {hi:g}] deg",
            line=int(lines[k]),
            field=f"{field} [{k + 1}]",
        )
    bad = np.diff(values) <= 0
    if np.any(bad):
        k = int(np.argmax(bad)) + 1
        raise PhotometryError(
            "angles must be strictly ascending", line=int(lines[k]), field=f"{field} [{k + 1}]"
        )
