"""Exception types of bearing_health: every bad input names the field and its allowed range."""

import math
from pathlib import Path


class BearingHealthError(Exception):
    """Base class of every error this package raises on purpose."""


class ParameterError(BearingHealthError, ValueError):
    """
    A parameter is outside its allowed range.

    The message always reads ``<field> = <value>: <allowed range>`` so that a CLI or a node can
    show it as one line.
    """

    def __init__(self, field, value, allowed):
        self.field = field
        self.value = value
        self.allowed = allowed
        super().__init__(f'{field} = {value!r}: {allowed}')


class ConvergenceError(BearingHealthError, RuntimeError):
    """A numerical solve did not converge; the message says which and with what residual."""


class SimulationError(BearingHealthError, RuntimeError):
    """The dynamic simulation became unstable (NaN or runaway state)."""


class SignalError(BearingHealthError, ValueError):
    """A signal cannot be analysed (NaN, constant, too short, too low a sample rate...)."""


class InputFormatError(BearingHealthError, ValueError):
    """An input file or message cannot be read (unknown format, missing channel, bad layout)."""


def require_range(field, value, low=None, high=None, low_inclusive=True,
                  high_inclusive=True):
    """Return ``float(value)`` if it lies in the range, else raise :class:`ParameterError`."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ParameterError(field, value, 'must be a number') from None
    if number != number or number in (float('inf'), float('-inf')):
        raise ParameterError(field, value, 'must be a finite number')
    low_ok = low is None or (number >= low if low_inclusive else number > low)
    high_ok = high is None or (number <= high if high_inclusive else number < high)
    if not (low_ok and high_ok):
        raise ParameterError(field, value, describe_range(low, high, low_inclusive,
                                                          high_inclusive))
    return number


def describe_range(low=None, high=None, low_inclusive=True, high_inclusive=True):
    """Say a numeric range in words, for error messages."""
    parts = []
    if low is not None:
        parts.append(f'{">=" if low_inclusive else ">"} {low:g}')
    if high is not None:
        parts.append(f'{"<=" if high_inclusive else "<"} {high:g}')
    return 'must be ' + ' and '.join(parts) if parts else 'any finite number'


def finite_or_none(value):
    """Return ``float(value)`` when it is a finite number, else None (for optional fields)."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        return None
    return number if math.isfinite(number) else None


def require_output_file(path, suffixes, option, what):
    """
    Return ``path`` as a Path for a new ``what`` file; raise unless it can be written.

    The suffix must be one of ``suffixes`` and the folder must exist (nothing is created): an
    output option ``option`` fails at once, before any work, with one line.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in suffixes:
        raise InputFormatError(f'{option} {path}: unknown {what} format {suffix or "(none)"!r}; '
                               f'use {" or ".join(suffixes)}')
    if not path.parent.is_dir():
        raise InputFormatError(f'{option} {path}: folder {path.parent} does not exist')
    return path
