"""Mock FMU for schedule tests: outputs its own time at the end of each step."""
from pythonfmu import Fmi2Causality, Fmi2Slave, Integer, Real


class MockClock(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.t_out = 0.0
        self.n_steps = 0
        self.register_variable(Real("t_out", causality=Fmi2Causality.output))
        self.register_variable(Integer("n_steps", causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        self.t_out = current_time + step_size
        self.n_steps += 1
        return True
