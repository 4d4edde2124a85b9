"""What a person looks at: the live dashboard, the pygame window, replays, reports
and the paper-style tables.  Builds on ``host.runtime`` and ``host.logs``."""
