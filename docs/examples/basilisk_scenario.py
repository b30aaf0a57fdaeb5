"""Fly a sunsim sun sensor in Basilisk: a 500 km circular orbit, nadir pointing, one orbit.

    pip install -e ".[basilisk]"
    sunsim export-model suparco-dss -o model.nc
    python docs/examples/basilisk_scenario.py model.nc

Basilisk's ``spacecraft`` module propagates the orbit (point-mass Earth gravity from
``simIncludeGravBody``) and the attitude; its ``eclipse`` module gives the shadow factor. The
Sun and the Earth come from sunsim's offline DE421 (``SunsimEphemeris``), not from Basilisk's
SPICE kernels, which it would download. Nadir pointing is torque-free: a spherical hub starts
in the Hill frame (x radial, y along-track, z orbit normal) spinning at the orbit rate about
z, which holds it nadir-pointing on a circular orbit. The orbit plane holds the Sun (beta angle
0), and the sensor looks 110° from zenith in that plane, so the Sun crosses its field as the
spacecraft goes into the Earth's shadow. docs/basilisk.md explains each part.
"""

from __future__ import annotations

import argparse

import numpy as np
from Basilisk.simulation import eclipse, spacecraft
from Basilisk.utilities import RigidBodyKinematics, SimulationBaseClass, macros, simIncludeGravBody

from sunsim.integrations.basilisk import SunsimEphemeris, SunsimSunSensor
from sunsim.physics.orbit import sun_position_km

EPOCH = "2025-03-20T12:00:00"
ALTITUDE_KM = 500.0
EARTH_RADIUS_M = 6_378_136.6  # Basilisk's Earth equatorial radius (m)


def unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def mounting(azimuth_deg: float = -110.0, roll_deg: float = 30.0) -> np.ndarray:
    """C_SB of a sensor whose boresight lies in the body x–y plane (the orbit plane)
    ``azimuth_deg`` from +x (zenith) towards +y (along-track), rolled ``roll_deg`` about it so
    that both projected angles change as the Sun crosses the field."""
    psi, rho = np.radians(azimuth_deg), np.radians(roll_deg)
    z = np.array([np.cos(psi), np.sin(psi), 0.0])
    x0, y0 = np.array([-np.sin(psi), np.cos(psi), 0.0]), np.array([0.0, 0.0, 1.0])
    x = np.cos(rho) * x0 + np.sin(rho) * y0
    return np.array([x, np.cross(z, x), z])


def initial_state(epoch: str, mu: float) -> dict:
    """Position, velocity, attitude (Hill frame) and rate of a circular orbit through the
    subsolar point whose plane holds the Sun."""
    sun = unit(sun_position_km(epoch, np.array([0.0]))[0])
    normal = unit(np.cross(sun, [0.0, 0.0, 1.0]))
    r = EARTH_RADIUS_M + ALTITUDE_KM * 1000.0
    r0, v_dir = r * sun, np.cross(normal, sun)
    dcm_BN = np.array([sun, v_dir, normal])
    return {"r": r0, "v": np.sqrt(mu / r) * v_dir, "sigma": RigidBodyKinematics.C2MRP(dcm_BN),
            "omega": np.array([0.0, 0.0, np.sqrt(mu / r**3)]), "period_s": 2 * np.pi *
            np.sqrt(r**3 / mu)}


def run(model: object, *, orbits: float = 1.0, step_s: float = 10.0, seed: int = 0,
        epoch: str = EPOCH, dcm_sensor_body: np.ndarray | None = None) -> dict:
    """Run the scenario; returns the sensor's per-step history and the recorded messages."""
    sim = SimulationBaseClass.SimBaseClass()
    sim.CreateNewProcess("dynamics").addTask(sim.CreateNewTask("task", macros.sec2nano(step_s)))

    sat = spacecraft.Spacecraft()
    sat.ModelTag = "sat"
    sat.hub.mHub = 50.0
    sat.hub.IHubPntBc_B = np.diag([2.0, 2.0, 2.0]).tolist()  # spherical: the spin stays put
    gravity = simIncludeGravBody.gravBodyFactory()
    earth = gravity.createEarth()
    earth.isCentralBody = True
    gravity.addBodiesTo(sat)
    init = initial_state(epoch, earth.mu)
    sat.hub.r_CN_NInit = init["r"].tolist()
    sat.hub.v_CN_NInit = init["v"].tolist()
    sat.hub.sigma_BNInit = np.asarray(init["sigma"]).tolist()
    sat.hub.omega_BN_BInit = init["omega"].tolist()

    ephemeris = SunsimEphemeris(epoch)
    ephemeris.ModelTag = "sunsimEphemeris"
    shadow = eclipse.Eclipse()
    shadow.ModelTag = "eclipse"
    shadow.sunInMsg.subscribeTo(ephemeris.sunOutMsg)
    shadow.addPlanetToModel(ephemeris.earthOutMsg)
    shadow.addSpacecraftToModel(sat.scStateOutMsg)

    sensor = SunsimSunSensor(model, mounting() if dcm_sensor_body is None else dcm_sensor_body,
                             seed=seed, record=True)
    sensor.ModelTag = "sunsimSunSensor"
    sensor.stateInMsg.subscribeTo(sat.scStateOutMsg)
    sensor.sunInMsg.subscribeTo(ephemeris.sunOutMsg)
    sensor.earthInMsg.subscribeTo(ephemeris.earthOutMsg)
    sensor.sunEclipseInMsg.subscribeTo(shadow.eclipseOutMsgs[0])

    # Higher priority runs first: the Sun, the spacecraft, its shadow, then the sensor.
    for module, priority in ((ephemeris, 300), (sat, 200), (shadow, 150), (sensor, 100)):
        sim.AddModelToTask("task", module, priority)
    states = sat.scStateOutMsg.recorder()
    shadows = shadow.eclipseOutMsgs[0].recorder()
    nav = sensor.navStateOutMsg.recorder()
    for rec in (states, shadows, nav):
        sim.AddModelToTask("task", rec)

    sim.InitializeSimulation()
    sim.ConfigureStopTime(macros.sec2nano(orbits * init["period_s"]))
    sim.ExecuteSimulation()
    history = {k: np.asarray(v) for k, v in sensor.history.items()}
    return {"history": history, "time_s": states.times() * macros.NANO2SEC,
            "r_BN_N": states.r_BN_N, "sigma_BN": states.sigma_BN,
            "shadow_factor": shadows.shadowFactor, "vehSunPntBdy": nav.vehSunPntBdy,
            "dcm_sensor_body": sensor.dcm_SB, "period_s": init["period_s"], "epoch": epoch}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("model", help="a model file from sunsim export-model")
    parser.add_argument("--step", type=float, default=10.0, help="task step (s)")
    args = parser.parse_args()
    out = run(args.model, step_s=args.step)
    h = out["history"]
    valid = h["valid"]
    cos = np.clip(np.sum(h["sun_true_S"][valid] * h["sun_measured_S"][valid], axis=1), -1, 1)
    error = np.degrees(np.arccos(cos))
    lit = out["shadow_factor"] > 0.5
    print(f"{valid.size} steps, {valid.sum()} with a sun vector, {np.sum(~lit)} in eclipse")
    if valid.any():
        print(f"angle error RMS {np.sqrt(np.mean(error**2)):.4f}°, max {error.max():.4f}°")


if __name__ == "__main__":
    main()
