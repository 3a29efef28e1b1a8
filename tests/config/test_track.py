"""roadside.config.track: the tracker's settings and the val grid they are chosen from."""

import pytest

from roadside.config import ConfigError, load_profile
from roadside.config.track import TrackSelectConfig


def test_the_grid_spans_every_listed_setting():
    grid = TrackSelectConfig(max_age_s=(1.0,), n_init=(3,), gate_chi2=(16.0,), accel_sigma_mps2=(2.0,),
                             duplicate_radius_m=(1.5, 2.5), occluder_margin_deg=(0.5, 1.0, 2.0)).settings()
    assert len(grid) == 6
    assert {(g["duplicate_radius_m"], g["occluder_margin_deg"]) for g in grid} == {
        (d, o) for d in (1.5, 2.5) for o in (0.5, 1.0, 2.0)}
    # the cpu profile searches the duplicate radius on the val sequences
    assert load_profile("cpu").track.select.duplicate_radius_m == (1.5, 2.5)


@pytest.mark.parametrize("field, value", [("duplicate_radius_m", ()), ("duplicate_radius_m", (11.0,)),
                                          ("occluder_margin_deg", (-1.0,))])
def test_bad_grid_values_are_refused(field, value):
    with pytest.raises(ConfigError, match=field):
        TrackSelectConfig(**{field: value})
