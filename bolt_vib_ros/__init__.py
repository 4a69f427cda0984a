"""bolt_vib_ros: a virtual bolt (Basava & Hess single-bolt assembly) on the ROS 2 graph."""

__version__ = '0.1.0'
