"""`python -m drake_dcm ...` runs the `drake-dcm` command line."""

import sys

from drake_dcm.cli import main

sys.exit(main())
