"""The DEM engine. Importing it sets the code-generation options of its kernels first (see
``codegen.configure_cpu_features``: before numba creates its code generator in this process)."""

from femdem_cli.dem.codegen import configure_cpu_features

configure_cpu_features()
