"""The choices of the scenario options, as literals: ``--help`` shows them without importing
the simulation (numpy, the controllers, the loop).

They are the cores' own tuples (``tests/cli/test_cli_startup.py`` checks that they are equal):
:data:`ros_fdsmc.sim.scenario.SCENARIOS`, :data:`ros_fdsmc.sim.controllers.CONTROLLERS`,
:data:`ros_fdsmc.sim.scenario.DELAY_PLACEMENTS`, :data:`ros_fdsmc.core.delay_model.DELAY_MODELS`,
:data:`ros_fdsmc.atlas.spec.ATLAS_CONTROLLERS` and the names of :data:`ros_fdsmc.atlas.axes.AXES`.
"""

SCENARIOS = ("chaos", "sync-nominal", "sync-uncertain")
CONTROLLERS = ("fdsmc", "paper", "pd", "smc", "smc-bl", "dsmc", "afdsmc")
DELAY_PLACEMENTS = ("through-relay", "at-actuator")
DELAY_MODELS = ("fixed", "uniform", "trace")
#: ``atlas --controllers`` and the ``atlas --axis`` names.
ATLAS_CONTROLLERS = ("fdsmc", "dsmc", "smc-bl", "pd", "afdsmc")
ATLAS_AXES = ("uncertainty", "dead_time", "assumed_dead_time", "noise_theta", "noise_dtheta",
              "lam", "K_s", "K_p", "K_d", "K_f", "phi", "delay_min", "delay_max", "delay_loss",
              "delay_jitter")
#: ``run``'s defaults: :data:`ros_fdsmc.launch.options.DEFAULT_COMPOSE`,
#: :data:`ros_fdsmc.protocol.topology.DEFAULT_WINDOW`, ``DEFAULT_CLOCK_STRIDE``, ``RECORDER``.
DEFAULT_COMPOSE = "all"
DEFAULT_WINDOW = 64
DEFAULT_CLOCK_STRIDE = 10
RECORDER = "recorder"
