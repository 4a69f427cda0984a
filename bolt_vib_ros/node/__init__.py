"""The parts of ``sim_node``, each with one job; only :mod:`bolt_vib_ros.sim_node` knows them all.

* :mod:`.parameter_bridge`: the parameter table -> declared, validated and coerced values;
* :mod:`.pacer`: wall clock against simulated time (how many steps a tick runs), no ROS;
* :mod:`.input_follower`: ``base_accel`` messages -> base motion on the integration grid;
* :mod:`.outputs`: one entry per output topic, and the ``/clock`` grid;
* :mod:`.diagnostics`: the ``/diagnostics`` key-values as a declarative list, no ROS;
* :mod:`.process`: ``main()``'s signal handling and ``--help``;
* :mod:`.launch_args`: launch arguments -> node parameters (used by ``launch/*.py``).

No part imports the node; each gets what it needs as arguments and returns plain values.
"""
