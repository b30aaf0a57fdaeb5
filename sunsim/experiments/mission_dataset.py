"""The variables of a mission's time series that the geometry alone gives (CF-style units and
long names), and the CF attributes of a yes/no flag, shared with the frames datasets."""

from __future__ import annotations

import numpy as np
import xarray as xr

from sunsim.cf import BOOLEAN_FLAG
from sunsim.experiments import mission_frames as mf
from sunsim.experiments.mission_geometry import Geometry
from sunsim.physics.attitude import as_quaternion
from sunsim.physics.eclipse import SHADOW_MEANINGS, shadow_state
from sunsim.physics.orbit import beta_angle_rad, distance_au

#: CF attributes of an int8 yes/no variable (:data:`sunsim.cf.BOOLEAN_FLAG`).
FLAG = BOOLEAN_FLAG
#: long_name of each coordinate of a mission dataset.
COORDINATES = {"time": "time of the mission step (UTC)", "sensor": "mission sensor name",
               "xyz": "Cartesian axis", "wxyz": "quaternion component (scalar first)",
               "component": "light component (direct, Earth albedo, stray)",
               "array": "linear array of the sensor (alpha along X, beta along Y)"}


def geometry_dataset(g: Geometry, sensor_names: list[str], sl: slice) -> xr.Dataset:
    """Steps ``sl`` of a mission's geometry: orbit, Sun, eclipse, attitude and each sensor's
    true view, with CF units and long names."""
    t = g.t_s[sl]
    times = np.datetime64(g.epoch.replace(tzinfo=None), "ns") + (t * 1e9).astype("timedelta64[ns]")
    beta = np.degrees(beta_angle_rad(g.r_km[sl], g.v_km_s[sl], g.sun.sun_unit[sl]))
    fixed = np.einsum("nij,nj->ni", g.to_earth_fixed[sl], g.r_km[sl])
    lat = np.degrees(np.arctan2(fixed[:, 2], np.hypot(fixed[:, 0], fixed[:, 1])))
    s_s, n_s = g.sun_sensor[sl], g.nadir_sensor[sl]
    a_true, b_true = mf.estimate_angles_deg(s_s)
    t1, t3, s3 = ("time",), ("time", "xyz"), ("time", "sensor", "xyz")
    data = {
        "t_s": (t1, t, {"units": "s", "long_name": "time since the mission epoch"}),
        "position_gcrs": (t3, g.r_km[sl], {"units": "km", "long_name": "spacecraft position "
                                           "(GCRS)"}),
        "velocity_gcrs": (t3, g.v_km_s[sl], {"units": "km s-1", "long_name": "spacecraft "
                                             "velocity (GCRS)"}),
        "altitude": (t1, g.altitude_km[sl], {"units": "km", "long_name": "altitude over the "
                                             "6371 km sphere"}),
        "latitude": (t1, lat, {"units": "degree_north", "long_name": "sub-satellite latitude "
                               "(geocentric)"}),
        "longitude": (t1, np.degrees(np.arctan2(fixed[:, 1], fixed[:, 0])),
                      {"units": "degree_east", "long_name": "sub-satellite longitude"}),
        "sun_gcrs": (t3, g.sun.sun_unit[sl], {"units": "1", "long_name": "unit vector to the "
                                              "Sun from the spacecraft (GCRS, apparent)"}),
        "sun_distance": (t1, distance_au(g.sun.sun_distance_km[sl]),
                         {"units": "au", "long_name": "Sun-spacecraft distance"}),
        "sun_visible_fraction": (t1, g.visible[sl], {"units": "1", "long_name": "limb-darkened"
                                                     " fraction of the solar flux not eclipsed"}),
        "eclipse_fraction": (t1, 1.0 - g.visible[sl], {"units": "1", "long_name": "fraction "
                                                       "of the solar flux hidden by the Earth"}),
        "shadow": (t1, shadow_state(g.visible[sl]), {
            "long_name": "shadow state", "flag_values": np.array([0, 1, 2], np.int8),
            "flag_meanings": SHADOW_MEANINGS}),
        "earth_angular_radius": (t1, np.degrees(g.sun.earth_radius_rad[sl]),
                                 {"units": "degree", "long_name": "angular radius of the Earth"}),
        "beta_angle": (t1, beta, {"units": "degree", "long_name": "Sun angle out of the "
                                  "orbit plane"}),
        "earth_lit_fraction": (t1, g.earth_lit_fraction[sl], {
            "units": "1", "long_name": "sunlit fraction of the visible Earth disk"}),
        "quaternion_body_to_gcrs": (("time", "wxyz"), as_quaternion(g.body[sl]), {
            "units": "1", "long_name": "attitude, body to GCRS, scalar first"}),
        "sun_sensor": (s3, s_s, {"units": "1", "long_name": "true unit sun vector, sensor "
                                 "frame"}),
        "alpha_true_deg": (("time", "sensor"), a_true, {"units": "degree",
                                                        "long_name": "true projected angle "
                                                                     "alpha"}),
        "beta_true_deg": (("time", "sensor"), b_true, {"units": "degree",
                                                       "long_name": "true projected angle "
                                                                    "beta"}),
        "sun_off_boresight": (("time", "sensor"), np.degrees(np.arccos(np.clip(
            s_s[..., 2], -1, 1))), {"units": "degree", "long_name": "Sun angle off the "
                                                                    "boresight"}),
        "sun_in_fov": (("time", "sensor"), g.sun_in_fov[sl].astype(np.int8), {
            "long_name": "Sun centre inside the design's geometric field", **FLAG}),
        "nadir_sensor": (s3, n_s, {"units": "1", "long_name": "unit vector to the Earth's "
                                   "centre, sensor frame"}),
        "earth_in_fov": (("time", "sensor"), g.earth_in_fov_sr[sl], {
            "units": "sr", "long_name": "solid angle of the Earth inside the field"}),
        "earth_lit_in_fov": (("time", "sensor"), g.earth_lit_in_fov_sr[sl], {
            "units": "sr", "long_name": "solid angle of the sunlit Earth inside the field"}),
    }
    coords = {"time": times, "sensor": list(sensor_names),
              "xyz": ["x", "y", "z"], "wxyz": ["w", "x", "y", "z"],
              "component": ["direct", "albedo", "stray"], "array": ["alpha", "beta"]}
    ds = xr.Dataset(data, coords=coords)
    for name, text in COORDINATES.items():
        ds[name].attrs["long_name"] = text
    return ds
