"""Parameter sweeps: grids, executors, the resumable store, chunks, NetCDF."""
