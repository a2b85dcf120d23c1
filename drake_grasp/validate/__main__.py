"""``python -m drake_grasp.validate``: see :mod:`drake_grasp.validate.cli`."""

import sys

from drake_grasp.validate.cli import main

if __name__ == "__main__":
    sys.exit(main())
