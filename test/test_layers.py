"""The tree's layers, read from the imports of every module (ast, not by importing them).

core imports nothing of the package outside core and never rclpy; ros/ imports core at most;
a product imports ros/, core/ and itself, and no product imports the benches. Compositions
allowed across products: monitor/run.py (bolts and their monitors in one process, ``make
run-monitored``) and study/files.py (a study's runs written by the one recorder's writer,
``--mcap``); the benches measure every product and may import any.
"""

import ast
import os

from conftest import REPO

PACKAGE = os.path.join(REPO, 'bolt_vib_ros')
PRODUCTS = {'sim', 'monitor', 'dashboard', 'record', 'study', 'bench'}
#: (module, product it may import besides ros and core)
COMPOSITIONS = {('monitor.run', 'sim'), ('study.files', 'record')}


def _imports():
    """``{module: {imported bolt_vib_ros module or top-level name}}``."""
    found = {}
    for folder, _, files in os.walk(PACKAGE):
        for name in files:
            if not name.endswith('.py'):
                continue
            path = os.path.join(folder, name)
            module = os.path.relpath(path, PACKAGE)[:-3].replace(os.sep, '.')
            with open(path) as fh:
                tree = ast.parse(fh.read(), path)
            names = set()
            for node in ast.walk(tree):
                if isinstance(node, ast.Import):
                    names.update(a.name for a in node.names)
                elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
                    names.add(node.module)
                    names.update(f'{node.module}.{a.name}' for a in node.names)
            found[module] = names
    return found


def _layer(name):
    """The package folder ``bolt_vib_ros.X...`` belongs to (None outside the package)."""
    parts = name.split('.')
    return parts[1] if parts[0] == 'bolt_vib_ros' and len(parts) > 1 else None


def test_core_imports_only_core_and_never_rclpy():
    for module, names in _imports().items():
        if module.startswith('core.'):
            outside = {n for n in names if _layer(n) not in (None, 'core')}
            assert not outside, (module, outside)
            assert not {n for n in names if n.split('.')[0] in ('rclpy', 'rcl_interfaces')}, module


def test_ros_layer_imports_no_product():
    for module, names in _imports().items():
        if module.startswith('ros.'):
            assert not {n for n in names if _layer(n) in PRODUCTS}, module


def test_products_import_only_the_layers_below_and_themselves():
    for module, names in _imports().items():
        own = module.split('.')[0]
        if own not in PRODUCTS or own == 'bench':
            continue
        for n in names:
            other = _layer(n)
            if other in PRODUCTS and other != own:
                assert (module, other) in COMPOSITIONS, (module, n)
