"""Batch work on dask.distributed (``engine``): the oracle tables' build (``oracle_build``), and the
scenario suites. It sits above planning and whole-body planning: it runs them, they never import it.
"""
