"""The thesis' and the experiment's numbers (SPEC 1), as shipped with the package."""

from __future__ import annotations

from functools import lru_cache
from importlib import resources

import yaml


@lru_cache(maxsize=1)
def thesis_values() -> dict:
    return yaml.safe_load(resources.files("hopper_sim").joinpath("data/thesis-values.yaml").read_text())


def beverloo_reference() -> dict:
    """{source: {kd: cm, slope_by_angle: {angle: (g/s)^(2/3) per cm}}} for experiment/plastic/elastic."""
    return thesis_values()["beverloo_fit"]


def empty_time_reference() -> list:
    return thesis_values()["empty_time"]
