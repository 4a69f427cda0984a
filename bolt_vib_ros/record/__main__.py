"""``python -m bolt_vib_ros.record``: the record command."""

import sys

from bolt_vib_ros.record.cli import main

sys.exit(main())
