"""Mock FMU for schedule tests: records the input value and the
communication point at each doStep, and counts its steps."""
from pythonfmu import Fmi2Causality, Fmi2Slave, Integer, Real


class MockProbe(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = 0.0
        self.seen = -1.0
        self.t_step = -1.0
        self.n_steps = 0
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("seen", causality=Fmi2Causality.output))
        self.register_variable(Real("t_step", causality=Fmi2Causality.output))
        self.register_variable(Integer("n_steps", causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        self.seen = self.u
        self.t_step = current_time
        self.n_steps += 1
        return True
