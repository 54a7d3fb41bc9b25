"""``python -m jumpctl`` runs the command line."""

import sys

from jumpctl.cli import main

sys.exit(main())
