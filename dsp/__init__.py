"""Target-independent numerics for rotorfdi: number formats and kernels (no I/O, no chip memory
map)."""
