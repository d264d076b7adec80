"""The DEM engine: the compiled step, the neighbour lists, the Engine that drives them."""

from ..compiled_cache import use_keyed_cache

use_keyed_cache()  # before any of its jitted functions is defined
