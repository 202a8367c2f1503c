"""`python -m gcs_tools.cli`: the same as `coax-gcs`."""

import sys

from gcs_tools.cli import main

sys.exit(main())
