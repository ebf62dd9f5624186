"""The ground floor: errors, input checks, files written whole, child processes, the
executor every batch runs on (a pool or Dask), progress lines and the report's document
model (typed tables). Imports no other floor."""
