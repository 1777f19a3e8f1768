"""``python -m ros_fdsmc`` is ``ros-fdsmc``."""

import sys

from ros_fdsmc.cli import main

sys.exit(main())
