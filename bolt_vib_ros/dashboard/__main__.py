"""``python -m bolt_vib_ros.dashboard``: the dashboard (its load figures: ``bench dashboard``)."""

import sys

if __name__ == '__main__':
    from bolt_vib_ros.dashboard.app import main
    sys.exit(main())
