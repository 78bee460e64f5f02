"""Mock FMU for failure tests: fails (do_step returns False) or outputs NaN
from a configurable time on."""
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.enums import Fmi2Status


class MockFaulty(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.fail_at = 1e9
        self.nan_at = 1e9
        self.y = 0.0
        self.register_variable(Real("fail_at", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.tunable))
        self.register_variable(Real("nan_at", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.tunable))
        self.register_variable(Real("y", causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        if current_time + step_size > self.fail_at + 1e-12:
            self.log("MockFaulty: deliberate failure", Fmi2Status.error)
            return False
        self.y = float("nan") if current_time + step_size > self.nan_at + 1e-12 else current_time
        return True
