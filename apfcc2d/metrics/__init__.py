"""Numbers from a run, accumulated step by step (``run_metrics``): pure numpy over arrays,
read by the simulation, the environments and the plots."""
