"""A slave controller that misbehaves at sample ``bad_at`` (a test helper process).

It is ``launch_scripts/external_pd_controller.py`` up to command ``bad_at - 1``; then, instead
of command ``bad_at``, it publishes ``[bad_at + 1, tau]`` (an index skipped), then
``[bad_at, NaN, tau2]`` (a non-finite torque), and then nothing more while it keeps running
(it stops answering). Run: ``python misbehaving_controller.py --ros-args -p bad_at:=300``.
"""

import importlib.util
import math
import sys
from pathlib import Path

EXAMPLE = Path(__file__).resolve().parents[2] / "launch_scripts" / "external_pd_controller.py"
_spec = importlib.util.spec_from_file_location("external_pd_controller", EXAMPLE)
example = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(example)


class _Misbehave:
    """Stands in for the node's publisher: passes commands ``k < bad_at`` on, then misbehaves."""

    def __init__(self, pub, bad_at: int) -> None:
        self.pub, self.bad_at = pub, bad_at

    def publish(self, msg) -> None:
        k = int(msg.data[0])
        if k < self.bad_at:
            self.pub.publish(msg)
        elif k == self.bad_at:
            tau1, tau2 = msg.data[1], msg.data[2]
            msg.data = [float(k + 1), tau1, tau2]  # skips index k
            self.pub.publish(msg)
            msg.data = [float(k), math.nan, tau2]  # the right index, a NaN torque
            self.pub.publish(msg)
        # k > bad_at: silence


class MisbehavingPD(example.ExternalPD):
    """The example PD with the publisher above."""

    def __init__(self) -> None:
        super().__init__()
        bad_at = self.declare_parameter("bad_at", 300).value
        self.pub = _Misbehave(self.pub, bad_at)


if __name__ == "__main__":
    example.ExternalPD = MisbehavingPD
    sys.exit(example.main())
