"""auv-sweep: many offline auv-sim runs from one spec, on a Dask cluster, resumable."""
