"""Everything on the PC: the link, sessions with the simulated robot, flashing,
knowledge-base tools, experiments and the ``djsm`` command.

Imports :mod:`protocol` and :mod:`sim`; the firmware is started as a process of its
own, or, where speed needs it, through ``firmware_model.boot`` alone.
"""
