"""The command layer: the ``modboat-verify`` command line, one module per command group.

Each module has ``register(subparsers)``; :mod:`modboat_verify.cli` collects them.

May import: every other layer.
"""
