"""Our filters against VQF, Madgwick, Mahony, the ahrs EKF and Fusion: see ``cosim/compare.py``.

``python -m benchmarks.compare [--runs 20] [--workers 2] ...`` is the same as
``attitude-fmu compare ...``; ``--help`` lists the options.
"""

import sys

from cosim.compare import main

if __name__ == "__main__":
    sys.exit(main())
