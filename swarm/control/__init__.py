"""Control mathematics: pure numpy/piqp, no I/O and no clocks."""
