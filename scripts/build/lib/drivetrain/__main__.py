"""``python -m drivetrain`` runs the start-up example (:mod:`drivetrain.example`)."""

import sys

from .example import main

sys.exit(main())
