"""Studies: grids and Monte Carlo of the core's runs (:mod:`.spec`), on Dask (:mod:`.execute`),
their files and report; the command in :mod:`.cli`."""
