"""``python -m firmware_model --port PORT --flash FILE``."""

import sys

from firmware_model import main

sys.exit(main())
