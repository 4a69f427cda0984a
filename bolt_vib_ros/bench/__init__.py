"""Benchmarks, apart from the product (they print figures; tests never time): one command.

    python -m bolt_vib_ros.bench [kernel] [options]     # the speed of the model (the default)
    python -m bolt_vib_ros.bench node|monitor|dashboard|soak [options]
    bench COMMAND --help                                # (console script) each one's options
"""

import importlib
import sys

#: The subcommands: module of this package and what it measures.
COMMANDS = {
    'kernel': 'the speed of the integration kernel, SciPy, the node and start-up',
    'node': 'what sensor-QoS subscribers receive from sim_node, and its CPU',
    'monitor': 'how fast the loosening monitor flags a loosening bolt, and its CPU',
    'dashboard': 'the load of the dashboard and its page on the node',
    'soak': 'load and soak runs of sim_node, measured from outside',
}


def main(argv=None):
    """``bench [COMMAND] ...``: the command's ``main`` with the rest of the arguments (no
    command, or options first: ``kernel``); its exit code. Bad arguments: exit 2."""
    from bolt_vib_ros.bench._proc import BenchError, loopback_env
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] in (['-h'], ['--help']):
        print(__doc__.split('\n\n')[0] + '\n\ncommands:\n' + '\n'.join(
            f'  {name:10s} {about}' for name, about in COMMANDS.items())
            + '\n\nwithout a command, the options are those of kernel:\n')
    name = argv.pop(0) if argv[:1] and argv[0] in COMMANDS else 'kernel'
    if argv[:1] and not argv[0].startswith('-'):
        print(f'bench: error: unknown command {argv[0]!r} (one of {", ".join(COMMANDS)})',
              file=sys.stderr)
        return 2
    loopback_env()
    try:
        return importlib.import_module(f'bolt_vib_ros.bench.{name}').main(argv)
    except BenchError as exc:
        print(f'bench {name}: {exc}', file=sys.stderr)
        return 1
    except KeyboardInterrupt:               # the sessions and children are closed by now
        print(f'bench {name}: interrupted', file=sys.stderr)
        return 130
