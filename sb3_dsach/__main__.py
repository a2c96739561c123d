"""``python -m sb3_dsach <command> ...`` (the same as the ``sb3-dsach`` console script)."""

import sys

from sb3_dsach.workflow.cli import main

if __name__ == "__main__":
    sys.exit(main())
