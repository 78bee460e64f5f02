"""Studies of many missions: the paper's studies and sweeps, Monte Carlo
over random seabeds (local or on a dask cluster), the engine comparison and
the tables they write."""
