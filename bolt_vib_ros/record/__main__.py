"""``python -m bolt_vib_ros.record``: the record command."""

import sys

from bolt_vib_ros.record.cli import main

if __name__ == '__main__':
    sys.exit(main())
