"""The parts of ``sim_node``, each with one job; only :mod:`bolt_vib_ros.sim_node` knows them all.

* :mod:`.parameter_bridge`: any parameter table -> declared, validated and coerced values
  (also used by ``bolt_monitor``);
* :mod:`.interface`: sim_node's rows of the table bound to the bridge, its ``--help`` text;
* :mod:`.changes`: an accepted parameter change -> the effects due, its log line, no ROS;
* :mod:`.run`: the simulator advanced in the chunks the pacer says are due, the run state
  (changes, reset, pause and input applied to it), no ROS;
* :mod:`.pacer`: wall clock against simulated time (how many steps a tick runs), no ROS;
* :mod:`.input_follower`: ``base_accel`` messages -> base motion on the integration grid;
* :mod:`.outputs`: one entry per output topic, and the ``/clock`` grid;
* :mod:`.diagnostics`: the ``/diagnostics`` key-values as a declarative list, the log lines,
  the internal-error count, no ROS;
* :mod:`.publishing`: the sample topics and ``/clock``, a tick's messages queued at their
  release times;
* :mod:`.releaser`: the thread that runs the ticks and publishes each sample at its own
  wall time;
* :mod:`.process`: ``main()``'s signal handling and ``--help`` (also ``bolt_monitor``'s);
* :mod:`.wire`: QoS profiles, the CDR header reader, taking queued messages, the
  DiagnosticStatus message (both nodes);
* :mod:`.launch_args`: launch arguments -> node parameters (used by ``launch/*.py``).

No part imports the node; each gets what it needs as arguments and returns plain values.
"""
