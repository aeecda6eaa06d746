"""A pythonfmu slave with the estimator FMU's I/O shape whose ``do_step`` does nothing.

``bench_fmu.py`` builds it to measure pythonfmu's own cost per step (the
floor under any Python FMU driven from fmpy).
"""

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real


class MinimalSlave(Fmi2Slave):
    """Nine Real inputs, 13 Real outputs, one Integer output."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for i in range(9):
            setattr(self, f"u{i}", 0.0)
            self.register_variable(Real(f"u{i}", causality=Fmi2Causality.input))
        for i in range(13):
            setattr(self, f"y{i}", 0.0)
            self.register_variable(Real(f"y{i}", causality=Fmi2Causality.output))
        self.s = 0
        self.register_variable(Integer("s", causality=Fmi2Causality.output,
                                       variability=Fmi2Variability.discrete))

    def do_step(self, current_time, step_size):
        return True
