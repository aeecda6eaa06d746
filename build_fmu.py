"""Build `dist/AttitudeEstimator.fmu` and `dist/DronePlant.fmu`: `python build_fmu.py [dest]`."""

import sys

from fmu_src.build import build

if __name__ == "__main__":
    for path in build(*sys.argv[1:2]):
        print(path)
