"""Numerical cores of the robot loop (numpy only): robot dynamics and its compiled kernels, the
RK4 integrator, delay lines and delay models, the desired trajectory and PD law, parameter
files and validation, the wall-clock schedule.

The package imports nothing on its own: ``__all__`` lists its modules (import the one you
need).
"""

__all__ = [
    "afdsmc_kernels",
    "applied_command_kernels",
    "budget",
    "data_dirs",
    "delay",
    "delay_model",
    "integrator",
    "kernels",
    "params_file",
    "regressor",
    "robot",
    "trajectory",
    "validate",
    "wall_clock",
]
