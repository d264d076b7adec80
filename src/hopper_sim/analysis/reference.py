"""The thesis' and the experiment's numbers (docs/model.md#thesis-numbers), as shipped with the package."""

from __future__ import annotations

from ..thesis import thesis_values


def beverloo_reference() -> dict:
    """{source: {kd: cm, slope_by_angle: {angle: (g/s)^(2/3) per cm}}} for experiment/plastic/elastic."""
    return thesis_values()["beverloo_fit"]


def empty_time_reference() -> list:
    return thesis_values()["empty_time"]
