"""The experiment engine: run specs, one run through the graph, dask batches and sweeps,
results and tables.
"""
