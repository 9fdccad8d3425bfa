"""Running scenarios: ``simulate`` and ``simulate_many``, populations, the public
``Plant``, user controllers, the kernels compiled once per machine and the
step-response metrics."""
