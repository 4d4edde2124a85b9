"""The robot from the PC: transports, the link, sessions, flashing, the firmware
processes and the knowledge-base snapshot.  Imports nothing of the other rooms but
the house-wide ``host.errors`` and ``host.outputs``."""
