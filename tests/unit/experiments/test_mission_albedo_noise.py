"""The mission's albedo noise record: the relative Monte Carlo error at the albedo's brightest
pixel over all arrays, NaN where no albedo light lands."""

import numpy as np

from sunsim.experiments.mission_frames import albedo_peak_rel_error


def _frames(albedo_a, err_a, albedo_b, err_b):
    def comp(values):  # (component, step, row, col): albedo is component 1
        out = np.zeros((3, len(values), 1, 3))
        out[1, :, 0, :] = values
        return out

    return ({"alpha": comp(albedo_a), "beta": comp(albedo_b)},
            {"alpha": comp(err_a), "beta": comp(err_b)})


def test_the_brightest_pixel_of_either_array_sets_the_error_and_darkness_gives_nan():
    power, stderr = _frames(
        albedo_a=[[1.0, 4.0, 2.0], [0.0, 0.0, 0.0], [5.0, 1.0, 0.0]],
        err_a=[[0.5, 0.4, 0.1], [0.0, 0.0, 0.0], [0.5, 0.3, 0.0]],
        albedo_b=[[3.0, 0.0, 0.0], [0.0, 0.0, 0.0], [1.0, 9.0, 0.0]],
        err_b=[[0.3, 0.0, 0.0], [0.0, 0.0, 0.0], [0.1, 1.8, 0.0]])
    rel = albedo_peak_rel_error(power, stderr)
    assert rel[0] == 0.4 / 4.0          # alpha's pixel 1 outshines beta's 3.0
    assert np.isnan(rel[1])             # no albedo light at all
    assert rel[2] == 1.8 / 9.0          # beta's pixel 1 outshines alpha's 5.0


def test_the_summary_warns_only_where_the_sunlit_earth_is_seen_and_noisy():
    import xarray as xr

    from sunsim.plots.mission import ALBEDO_MC_LIMIT, _albedo_noise_lines

    def dataset(rel, lit_sr):
        return xr.Dataset({"albedo_mc_rel_error": (("time", "sensor"), np.array(rel)),
                           "earth_lit_in_fov": (("time", "sensor"), np.array(lit_sr))},
                          coords={"sensor": ["up", "limb"]})

    never_seen = dataset([[np.nan, 0.9], [np.nan, 0.8]], [[0.0, 0.0], [0.0, 0.0]])
    assert _albedo_noise_lines(never_seen) == []
    noisy = dataset([[np.nan, 0.6], [np.nan, 0.5]], [[0.0, 0.7], [0.0, 0.7]])
    text = " ".join(_albedo_noise_lines(noisy))
    assert "limb 55 %" in text
    assert "up" not in text
    assert "raise `render.albedo_rays`" in text
    smooth = dataset([[np.nan, ALBEDO_MC_LIMIT / 2], [np.nan, ALBEDO_MC_LIMIT / 2]],
                     [[0.0, 0.7], [0.0, 0.7]])
    assert "raise" not in " ".join(_albedo_noise_lines(smooth))
