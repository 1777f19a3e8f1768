"""Atlas heat maps label their axes with units (from the axis table)."""

from ros_fdsmc.atlas.axes import AXES
from ros_fdsmc.atlas.maps import axis_label


def test_every_axis_label_has_a_unit_or_says_it_has_none():
    """Reference: ``AXES`` units (s, rad, rad/s); unit-less axes say what they are."""
    assert axis_label("dead_time") == "dead_time (s)"
    assert axis_label("noise_theta") == "noise_theta (rad)"
    assert axis_label("uncertainty").startswith("uncertainty u (relative")
    assert axis_label("delay_loss") == "delay_loss (probability)"
    for name in AXES:
        assert axis_label(name).endswith(")"), name
