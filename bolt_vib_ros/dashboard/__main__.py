"""``python -m bolt_vib_ros.dashboard`` (``--bench``: the load figures, see :mod:`.bench`)."""

import sys

if __name__ == '__main__':
    if '--bench' in sys.argv[1:]:
        from bolt_vib_ros.bench.dashboard import main as bench_main
        sys.exit(bench_main([a for a in sys.argv[1:] if a != '--bench']))
    from bolt_vib_ros.dashboard.node import main
    sys.exit(main())
