"""Studies of the core's runs: grids and Monte Carlo (:mod:`.spec`) on Dask (:mod:`.execute`),
their files (:mod:`.files`) and report (:mod:`.report`); the command in :mod:`.cli`."""
