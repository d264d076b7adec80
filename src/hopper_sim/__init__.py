"""hopper_sim: DEM simulation of granular discharge from a quasi-2D hopper."""

__version__ = "0.1.0"
