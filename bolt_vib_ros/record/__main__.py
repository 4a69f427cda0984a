"""``python -m bolt_vib_ros.record``: the record command."""

from bolt_vib_ros.record.cli import main

if __name__ == '__main__':
    raise SystemExit(main())
