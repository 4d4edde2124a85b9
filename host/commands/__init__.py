"""One module per ``djsm`` subcommand.

Each module has ``NAME``, ``HELP``, ``register(parser)`` that adds its options to its
own subparser, and ``main(args) -> int``.  ``host.cli`` lists the modules in
``COMMANDS``; adding a command is one new module and one line there.
"""
