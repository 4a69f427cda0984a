"""The loosening monitor: the verdict without ROS in :mod:`.core`, the node in :mod:`.node`."""
