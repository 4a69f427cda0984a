"""Live dashboard of a virtual bolt in the browser (``ros2 run bolt_vib_ros dashboard``).

:mod:`.node` is the ROS node ``bolt_dashboard`` (subscriptions, buffers, controls),
:mod:`.server` the aiohttp web server beside it, :mod:`.decimate` the min/max decimation,
``static/`` the page and uPlot. Reference: ``docs/dashboard.md``.
"""
