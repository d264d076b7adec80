"""What every hopper-sim command shares: the parser with the project's help and error format,
the argument types that name the option and what it allows, and the printing of a result."""

from __future__ import annotations

import argparse
import json
import math
import re

from .errors import ParameterError


def emit(result: dict, as_json: bool):
    """Print a result as one JSON object (numpy scalars as floats, inf and NaN as null) or as
    aligned key-value lines."""
    clean = {k: (float(v) if hasattr(v, "item") else v) for k, v in result.items()}
    clean = {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in clean.items()}
    if as_json:
        print(json.dumps(clean))
    else:
        for k, v in clean.items():
            print(f"{k:28s} {v}")


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Every option's help ends with its default, unless the help already says it (options whose
    default is None describe what None means themselves)."""

    def _get_help_string(self, action):
        text = action.help or ""
        if "default" in text or action.default in (None, argparse.SUPPRESS) or action.required:
            return text
        return super()._get_help_string(action)


class Parser(argparse.ArgumentParser):
    """argparse with the project's help format and one-line errors (exit code 2)."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", HelpFormatter)
        super().__init__(*args, **kwargs)

    def error(self, message):
        # "argument --threads: --threads = 5 is ..." says the option's name twice.
        message = re.sub(r"^argument (\S+): (?=\1 = )", "", message)
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _type(name, convert, lo=None, what="a finite number", hint=""):
    """An argparse type: text -> convert(text), finite and, if ``lo`` is given, above it (ints:
    at least it). ``what`` says what is allowed."""
    def conv(text):
        try:
            v = convert(text)
        except (ValueError, OverflowError):
            v = None
        ok = v is not None and math.isfinite(v)
        if ok and lo is not None:
            ok = v >= lo if isinstance(v, int) else v > lo
        if not ok:
            raise argparse.ArgumentTypeError(f"{name} = {text} is invalid; allowed: {what}{hint}")
        return v
    return conv


def _integer(text):
    """An integer, also written as an integral float (1e3, 300.0), as in the scene config."""
    try:
        return int(text)
    except ValueError:
        v = float(text)
        if not v.is_integer():
            raise ValueError(text)
        return int(v)


def finite(name, hint=""):
    return _type(name, float, hint=hint)


def positive(name):
    return _type(name, float, 0.0, what="a finite number > 0")


def integer_at_least(name, lo):
    return _type(name, _integer, lo, what=f"an integer >= {lo}")


def thread_count(name="--threads"):
    """1 to the most threads numba allows here (numba.config.NUMBA_NUM_THREADS)."""
    def conv(text):
        from .scene.config import check_threads

        v = _type(name, _integer, what="an integer")(text)  # 0 and 5 (of 2) go on to the range
        try:
            return check_threads(v, name)
        except ParameterError as exc:
            raise argparse.ArgumentTypeError(str(exc))
    return conv
