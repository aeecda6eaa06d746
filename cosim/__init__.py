"""Co-simulation of ``DronePlant.fmu`` and ``AttitudeEstimator.fmu`` with fmpy.

``fmu.Slave`` drives one FMU by variable name; ``master.cosimulate`` couples
the two; ``cli`` is the ``attitude-fmu`` command.
"""
