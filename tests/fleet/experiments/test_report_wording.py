"""The report's Figure 32 reading follows the measured direction of the battery error, not a fixed phrase."""

from __future__ import annotations

import math

from fleet.experiments.report import _battery_direction


def test_figure_32_is_called_opposite_when_the_synthetic_cid_over_predicts():
    over = _battery_direction(2.6)
    assert "opposite of the seed" in over and "2.60" in over and "in line" not in over
    under = _battery_direction(0.3)
    assert "as in the seed" in under and "opposite" not in under
    assert "no completed task" in _battery_direction(math.nan)
