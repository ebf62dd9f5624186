"""Many runs beyond one: scenarios, resumable sweeps on a pool or Dask, gain tuning, and
the warm-up that compiles every kind of run before they are spread over processes."""
