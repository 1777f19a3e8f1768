#!/usr/bin/env python3
"""Launch the master-slave node graph: the same as ``ros-fdsmc run`` (all its options).

Example: ``python launch_scripts/master_slave.py --scenario sync-uncertain --duration 5``
"""

import sys

from ros_fdsmc.cli import main

if __name__ == "__main__":
    sys.exit(main(["run", *sys.argv[1:]]))
