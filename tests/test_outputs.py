"""The stacked observation operators (railvib.outputs)."""

import numpy as np
import pytest
from _cases import case, short_case1

from railvib import newmark, track, vehicle
from railvib.outputs import COMPONENTS, Observation, Observed


def test_first_rows_of_an_output_observe_what_the_whole_observation_does_there():
    """An observation cut to the first rows of one output records those rows and every other output exactly as the
    whole one does (the outputs after it move up); asking for more rows than the output has is refused."""
    c = case(short_case1())
    tr, ve = track.assemble(c), vehicle.build(c)
    whole = Observation.of(Observed(tr, ve, np.array([10.0, 12.0, 14.0])))
    cut = whole.first_rows("rail_displacement", 1)
    rng = np.random.default_rng(0)
    state = newmark.State(*(rng.standard_normal(Observed(tr, ve, np.zeros(0)).size(name)) for name in COMPONENTS))
    full, got = whole.observe(state), cut.observe(state)
    assert cut.size == whole.size - 2 and cut.names == whole.names
    for name in whole.names:
        expected = full[whole.slices[name]]
        np.testing.assert_array_equal(got[cut.slices[name]], expected[:1] if name == "rail_displacement" else expected)
    with pytest.raises(ValueError, match="rail_displacement: 4 rows asked of its 3"):
        whole.first_rows("rail_displacement", 4)
