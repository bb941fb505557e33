"""Load ramps (ldem.model.Ramp): continuity, end time and the kinetic ramp's growth law."""
import math

import numpy as np
import pytest

from ldem.model import Ramp


def _rate(ramp, t, h=1e-9):
    return (ramp(t + h) - ramp(t - h)) / (2 * h)


KINETIC = Ramp("kinetic", 0.25, growth_rate=17.0, start_fraction=0.05)


def test_kinetic_ramp_is_smooth_at_its_knots():
    """Displacement and rate are continuous where the formula changes (to 1e-6 relative)."""
    for t in KINETIC.knots()[:2]:
        assert KINETIC(t - 1e-12) == pytest.approx(KINETIC(t + 1e-12), rel=1e-9)
        assert _rate(KINETIC, t - 1e-6) == pytest.approx(_rate(KINETIC, t + 1e-6), rel=1e-4)


def test_kinetic_ramp_rate_is_proportional_to_displacement_in_its_growth_phase():
    """v / u = growth_rate between the rise and the constant rate; after it v = 1 / duration."""
    t1, s1, w1, t2, s2, w0 = KINETIC.kinetic_phases()
    assert w1 == pytest.approx(17.0 * 0.05) and s2 == pytest.approx(w0 / 17.0)
    for t in np.linspace(t1 + 1e-4, t2 - 1e-4, 7):
        assert _rate(KINETIC, t) / KINETIC(t) == pytest.approx(17.0, rel=1e-5)
    assert _rate(KINETIC, 0.5 * (t2 + KINETIC.end_time)) == pytest.approx(4.0, rel=1e-6)


def test_kinetic_ramp_reaches_one_at_its_end_time():
    assert KINETIC(KINETIC.end_time) == pytest.approx(1.0, rel=1e-12)
    t1, s1, _, t2, s2, w0 = KINETIC.kinetic_phases()
    assert KINETIC.end_time == pytest.approx(t1 + math.log(s2 / s1) / 17.0 + (1 - s2) / w0)


def test_kinetic_ramp_without_growth_phase_is_a_smooth_linear_start():
    """A growth rate fast enough to reach the final rate within the rise: no exponential."""
    r = Ramp("kinetic", 0.25, growth_rate=1.0e3, start_fraction=0.05)
    t1, s1, w1, t2, s2, w0 = r.kinetic_phases()
    assert t2 == t1 and w1 == w0 and r(r.end_time) == pytest.approx(1.0)


def test_kinetic_ramp_needs_its_parameters():
    with pytest.raises(ValueError, match="growth_rate"):
        Ramp("kinetic", 0.25)


@pytest.mark.parametrize("kind", ["smooth_linear", "linear", "smoothstep"])
def test_other_ramps_end_at_their_duration(kind):
    r = Ramp(kind, 0.2, 0.05)
    assert r.end_time == 0.2 and r(0.2) == pytest.approx(1.0)
