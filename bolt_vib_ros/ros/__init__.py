"""The ROS layer every node shares: parameter tables, process handling, wire, launch plans.
Nothing product-specific enters here; it imports ``core`` at most."""
