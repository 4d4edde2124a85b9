"""Where the tests find the repository and their data, wherever in tests/ a test lives."""

from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
DATA = REPO / "tests" / "data"
#: A small ring track: fast runs whose figures still mean something.
RING = str(DATA / "ring.json")
