"""femdem: double-scale FEM x DEM simulation of granular materials."""

__version__ = "0.1.0"
