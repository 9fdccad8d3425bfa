"""User-facing layer, one job per folder: ``config`` (scenario files, keys), ``run``
(simulate, populations, the plant), ``results`` (files on disk), ``figures``, ``studies``
(sweeps, studies at scale, tuning and their commands) and ``cli`` (the command line)."""
