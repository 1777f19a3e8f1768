"""Options and helpers shared by the ``simulate`` and ``run`` sub-commands.

``ros-fdsmc run`` and ``ros-fdsmc simulate`` take the same scenario and controller options with
the same defaults, so a graph run and its reference are one flag apart.
"""

from __future__ import annotations

import argparse
import sys
import time
from typing import TYPE_CHECKING

from ros_fdsmc.cli.choices import SCENARIOS

if TYPE_CHECKING:
    from ros_fdsmc.sim.scenario import Scenario


def add_scenario_options(p: argparse.ArgumentParser) -> None:
    """Add ``--scenario --controller --delay-placement --L --duration --params``."""
    from ros_fdsmc.cli.choices import CONTROLLERS, DELAY_PLACEMENTS

    p.add_argument("--scenario", choices=SCENARIOS, default="sync-nominal",
                   help="chaos: one robot under PD through dead time L (default 15 ms); "
                        "sync-nominal / sync-uncertain: master (L = 5 ms) and slave "
                        "(L = 15 ms, nominal or Eq. 26 parameters). Default: %(default)s")
    p.add_argument("--controller", choices=CONTROLLERS, default="fdsmc" if "fdsmc" in
                   CONTROLLERS else "pd",
                   help="slave controller (sync scenarios). Default: %(default)s")
    p.add_argument("--controller-module", default=None, metavar="PATH:CLASS",
                   help="your own slave controller class in a Python file (replaces "
                        "--controller; interface in docs/controller.md)")
    p.add_argument("--delay-placement", choices=DELAY_PLACEMENTS, default="through-relay",
                   help="through-relay: the controller's torque reaches the slave after its "
                        "15 ms dead time (physical); at-actuator: the paper's assumption that "
                        "the torque at the joints is designed directly. Default: %(default)s")
    p.add_argument("--L", type=float, default=None, metavar="S",
                   help="dead time in s of the chaos robot (default 0.015) or of the master "
                        "(sync scenarios; default from the parameter files, 0.005); a whole "
                        "number of control periods")
    p.add_argument("--duration", type=float, default=20.0, metavar="S",
                   help="simulated time in s (default %(default)s)")
    p.add_argument("--params", action="append", default=[], metavar="FILE",
                   help="ROS 2 parameter file merged over msgs_config/params/default.yaml "
                        "(repeatable; later files win)")


#: ``--delay-*`` flags -> relay parameter names (docs/semantics.md, uncertain delay).
DELAY_FLAGS = ("delay_model", "delay_min", "delay_max", "delay_loss", "delay_trace",
               "delay_seed")


def add_delay_options(p: argparse.ArgumentParser) -> None:
    """Add ``--delay-model --delay-min --delay-max --delay-loss --delay-trace --delay-seed``
    (the slave relay's delay model; defaults from the parameter files: fixed 15 ms)."""
    from ros_fdsmc.cli.choices import DELAY_MODELS

    g = p.add_argument_group("uncertain delay of the slave's relay (docs/semantics.md)")
    g.add_argument("--delay-model", choices=DELAY_MODELS, default=None,
                   help="fixed: every command after dead_time; uniform: each after a seeded "
                        "delay uniform on [--delay-min, --delay-max]; trace: delays and losses "
                        "from --delay-trace. The actuator applies the newest command arrived. "
                        "Default: relay_slave.delay_model of the files (fixed)")
    g.add_argument("--delay-min", type=float, default=None, metavar="S",
                   help="smallest delay in s (whole periods; default: the dead time)")
    g.add_argument("--delay-max", type=float, default=None, metavar="S",
                   help="largest delay in s (whole periods; default: the dead time)")
    g.add_argument("--delay-loss", type=float, default=None, metavar="P",
                   help="probability in [0, 1) that a command is lost (default 0)")
    g.add_argument("--delay-trace", default=None, metavar="FILE",
                   help="CSV, header delay_s, one row per command: delay in s or 'lost'")
    g.add_argument("--delay-seed", type=int, default=None, metavar="N",
                   help="seed of the delays and losses (default 0)")


def scenario_from_args(args: argparse.Namespace) -> Scenario:
    """Build the scenario the options describe."""
    from ros_fdsmc.sim.controllers import controller_config
    from ros_fdsmc.sim.scenario import build_scenario

    ctrl = controller_config(args.controller, args.delay_placement,
                             getattr(args, "controller_module", None) or "")
    from ros_fdsmc.core.validate import non_negative

    delay = {k: getattr(args, k, None) for k in DELAY_FLAGS}
    for key in ("delay_min", "delay_max"):  # -1 = "the dead time" only inside the files
        if delay[key] is not None:
            non_negative(f"--{key.replace('_', '-')}", delay[key])
    return build_scenario(args.scenario, param_files=args.params, duration=args.duration,
                          L=args.L, controller=ctrl, delay=delay)


def check_before_run(sc: Scenario, args: argparse.Namespace,
                     window: int | None = None) -> None:
    """Refuse, before anything starts, an ``--out`` that cannot be written and a run the
    machine cannot hold (memory) or finish within a day (:mod:`ros_fdsmc.core.budget`): the
    reference (``window`` None) or the graph with back-pressure ``window``."""
    from ros_fdsmc.core import budget
    from ros_fdsmc.core.validate import output_file

    if getattr(args, "out", None):  # not a whole run lost to a typo in the path
        output_file("--out", args.out, (".csv", ".npz"))

    if window is None:
        budget.check_simulate(sc)
        return
    from ros_fdsmc.protocol.lockstep import history_depth

    budget.check_graph(sc, history_depth(window, budget.max_delay_steps(sc)))


class ProgressLine:
    """Prints ``sim time, real-time factor`` to stderr at most once per ``every`` wall seconds.

    Parameters
    ----------
    label : str
        Prefix of the line.
    control_period : float
        ``h`` (s), to turn step counts into sim time.
    enabled : bool
        Print nothing when false.
    every : float
        Wall seconds between lines.
    """

    def __init__(self, label: str, control_period: float, enabled: bool = True,
                 every: float = 1.0) -> None:
        self.label, self.h, self.enabled, self.every = label, control_period, enabled, every
        self.t0 = time.perf_counter()
        self.last = self.t0

    def __call__(self, k: int, n: int) -> None:
        """Report step ``k`` of ``n``."""
        now = time.perf_counter()
        if not self.enabled or now - self.last < self.every:
            return
        self.last = now
        sim = k * self.h
        rtf = sim / max(now - self.t0, 1e-9)
        print(f"{self.label}: t = {sim:7.2f} / {n * self.h:.2f} s sim, {100 * k / n:5.1f} %, "
              f"real-time factor {rtf:6.1f}", file=sys.stderr, flush=True)
