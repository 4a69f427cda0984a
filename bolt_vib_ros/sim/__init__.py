"""The bolt node (``sim_node``): the wiring in :mod:`.node`, each part one job, no part imports
the node."""
