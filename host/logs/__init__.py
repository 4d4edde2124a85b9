"""Session logs: the writer (:mod:`.writer`), the reader (:mod:`.reader`) and the MCAP
export (:mod:`.mcap`), which reads what the writer wrote.  Builds on ``host.runtime``."""
