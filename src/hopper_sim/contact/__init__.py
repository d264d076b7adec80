"""The contact sub-models: the laws, their dispatch in the kernel, their units and calibration."""

from ..compiled_cache import use_keyed_cache

use_keyed_cache()  # before any of its jitted functions is defined
