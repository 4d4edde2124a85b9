"""Everything on the PC: the link, sessions with the simulated robot, flashing,
knowledge-base tools, logs, experiments and the ``djsm`` command.

Imports :mod:`protocol` and :mod:`sim`; the firmware is started as a process of its
own, or, where speed needs it, through ``firmware_model.boot`` alone.

The package is in rooms whose imports run one way (``tests/test_architecture.py``
checks it); a module may import from its own room and the rooms before it:

=================  ==============================================================
``errors``,        the one exception tree, output paths, README/doc blocks
``outputs``,
``doc_blocks``
``runtime``        the robot from the PC: transports, link, session, flasher,
                   firmware processes, the knowledge-base snapshot
``logs``           session logs: writer, reader, MCAP export
``ui``             what a person looks at: dashboard, window, replay, report, tables
``lab``            research: presets, experiments, evaluation, sweeps, studies,
                   store, pages, baselines, benchmarks
``commands``       one thin module per ``djsm`` subcommand
``cli``            the ``djsm`` entry point
=================  ==============================================================
"""
