"""The bolt node ``sim_node``: wiring in :mod:`.node`, one job per part, none imports the node."""
