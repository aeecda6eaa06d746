"""The FMI 2.0 co-simulation FMUs: slave classes and their reproducible build.

``attitude_estimator.py`` and ``drone_plant.py`` are the pythonfmu slave
modules (bundled into the FMUs, not imported from here); ``build`` makes the
``.fmu`` files.
"""
