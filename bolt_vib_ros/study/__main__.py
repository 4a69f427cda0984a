"""``python -m bolt_vib_ros.study``: the study command."""

from bolt_vib_ros.study.cli import main

if __name__ == '__main__':
    raise SystemExit(main())
