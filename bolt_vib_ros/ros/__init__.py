"""The ROS layer every node shares: parameter tables, process handling, wire helpers, launch
planning. Nothing product-specific enters here; it imports ``core`` at most."""
