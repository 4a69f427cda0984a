"""Live dashboard of a virtual bolt in the browser: :mod:`.node` (the ROS node and its
buffers), :mod:`.interface` (its parameters), :mod:`.server` (the web server beside it),
:mod:`.decimate` (min/max decimation), ``static/`` (the page). Reference: docs/dashboard.md.
"""
