"""`python -m glossy_validation --glossy PATH [--quick] [--eye x,y,z --target x,y,z] [--out DIR]`."""

import sys

from .run import main

sys.exit(main())
